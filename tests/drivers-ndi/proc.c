/* Child-process helpers for the NDI tests. */
#include "proc.h"

#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "test_spawn.h"

extern char **environ;

int64_t test_mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

const char *test_bin(const char *rel, char *buf, size_t cap)
{
    snprintf(buf, cap, "%s/%s", AXYB_BINARY_DIR, rel);
    return buf;
}

int child_start(child *c, char *const argv[])
{
    int p[2];
    memset(c, 0, sizeof *c);
    if (pipe2(p, O_CLOEXEC) != 0)
        return -1;
    /* stdout into the pipe; the child dies with the test (test_spawn.h). */
    c->pid = test_spawn(argv[0], argv, environ, -1, p[1], -1);
    int e = errno;
    close(p[1]);
    if (c->pid < 0) {
        close(p[0]);
        errno = e;
        return -1;
    }
    c->out = p[0];
    fcntl(c->out, F_SETFL, O_NONBLOCK);
    return 0;
}

int child_line(child *c, char *line, size_t cap, int timeout_ms)
{
    int64_t end = test_mono_us() + (int64_t)timeout_ms * 1000;
    for (;;) {
        char *nl = memchr(c->buf, '\n', c->len);
        if (nl) {
            size_t n = (size_t)(nl - c->buf);
            snprintf(line, cap, "%.*s", (int)n, c->buf);
            memmove(c->buf, nl + 1, c->len - n - 1);
            c->len -= n + 1;
            return 1;
        }
        int64_t left = end - test_mono_us();
        if (left <= 0)
            return 0;
        struct pollfd pf = {c->out, POLLIN, 0};
        poll(&pf, 1, (int)(left / 1000) + 1);
        ssize_t r = read(c->out, c->buf + c->len, sizeof c->buf - c->len - 1);
        if (r == 0)
            return -1;
        if (r > 0)
            c->len += (size_t)r;
    }
}

int child_wait(child *c, int timeout_ms)
{
    int64_t end = test_mono_us() + (int64_t)timeout_ms * 1000;
    int st;
    while (test_mono_us() < end) {
        pid_t w = waitpid(c->pid, &st, WNOHANG);
        if (w == c->pid) {
            close(c->out);
            c->pid = 0;
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
        }
        usleep(10000);
    }
    return -1;
}

int child_stop(child *c)
{
    if (c->pid <= 0)
        return -1;
    kill(c->pid, SIGTERM);
    int r = child_wait(c, 5000);
    if (r < 0) {
        kill(c->pid, SIGKILL);
        r = child_wait(c, 5000);
    }
    return r;
}

int child_stop_signal(child *c)
{
    return c->pid > 0 ? kill(c->pid, SIGTERM) : -1;
}
