/* axybd — event loop plumbing (see loop.h). */
#include "loop.h"

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

struct loop {
    int ep, tfd, sfd;
};

int64_t loop_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int64_t loop_real_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

loop *loop_create(char *err, size_t err_len)
{
    loop *l = calloc(1, sizeof *l);
    if (l == NULL) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    l->ep = l->tfd = l->sfd = -1;
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGHUP);
    sigaddset(&set, SIGUSR1);
    if (sigprocmask(SIG_BLOCK, &set, NULL) != 0 ||
        (l->sfd = signalfd(-1, &set, SFD_CLOEXEC | SFD_NONBLOCK)) < 0 ||
        (l->tfd = timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK)) < 0 ||
        (l->ep = epoll_create1(EPOLL_CLOEXEC)) < 0 || loop_watch(l, l->sfd) != 0 ||
        loop_watch(l, l->tfd) != 0) {
        snprintf(err, err_len, "event loop setup: %s", strerror(errno));
        loop_destroy(l);
        return NULL;
    }
    return l;
}

void loop_destroy(loop *l)
{
    if (l == NULL)
        return;
    if (l->ep >= 0)
        close(l->ep);
    if (l->tfd >= 0)
        close(l->tfd);
    if (l->sfd >= 0)
        close(l->sfd);
    free(l);
}

int loop_watch(loop *l, int fd)
{
    struct epoll_event e;
    memset(&e, 0, sizeof e);
    e.events = EPOLLIN;
    e.data.fd = fd;
    return epoll_ctl(l->ep, EPOLL_CTL_ADD, fd, &e) == 0 || errno == EEXIST ? 0 : -1;
}

int loop_unwatch(loop *l, int fd)
{
    return epoll_ctl(l->ep, EPOLL_CTL_DEL, fd, NULL);
}

int loop_arm(loop *l, int64_t mono_us)
{
    struct itimerspec its;
    memset(&its, 0, sizeof its);
    if (mono_us >= 0) {
        if (mono_us == 0)
            mono_us = 1; /* 0 would disarm */
        its.it_value.tv_sec = mono_us / 1000000;
        its.it_value.tv_nsec = (long)(mono_us % 1000000) * 1000;
    }
    return timerfd_settime(l->tfd, TFD_TIMER_ABSTIME, &its, NULL);
}

int loop_wait(loop *l, loop_event *ev, int max, int timeout_ms)
{
    struct epoll_event e[16];
    if (max > 16)
        max = 16;
    int n = epoll_wait(l->ep, e, max, timeout_ms);
    if (n < 0)
        return errno == EINTR ? 0 : -1;
    int out = 0;
    for (int i = 0; i < n; i++) {
        int fd = e[i].data.fd;
        if (fd == l->tfd) {
            uint64_t expirations;
            if (read(l->tfd, &expirations, sizeof expirations) < 0 && errno != EAGAIN)
                continue;
            ev[out].kind = LOOP_TIMER;
            ev[out].fd = fd;
            out++;
        } else if (fd == l->sfd) {
            struct signalfd_siginfo si;
            if (read(l->sfd, &si, sizeof si) != (ssize_t)sizeof si)
                continue;
            ev[out].kind = LOOP_SIGNAL;
            ev[out].fd = fd;
            ev[out].signo = (int)si.ssi_signo;
            out++;
        } else {
            ev[out].kind = LOOP_FD;
            ev[out].fd = fd;
            out++;
        }
    }
    return out;
}
