/* systemd notify protocol on a socket the test binds (path and abstract namespace): READY=1,
 * STATUS=, WATCHDOG=1 at half of WATCHDOG_USEC, pings that stop while the loop stalls — the
 * process stopped (SIGSTOP) or the loop blocked inside an iteration (the documented test hook
 * AXYBD_DEBUG_STALL_MS + SIGUSR1) — and resume after, and STOPPING=1 on SIGTERM. */
#include <errno.h>
#include <poll.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cmocka.h>

#include "harness.h"

#define PORT 7821

static int64_t mono_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000 + ts.tv_nsec / 1000000;
}

static int bind_socket(const char *name, int abstract)
{
    int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    assert_true(fd >= 0);
    struct sockaddr_un a;
    memset(&a, 0, sizeof a);
    a.sun_family = AF_UNIX;
    socklen_t len;
    if (abstract) {
        a.sun_path[0] = '\0';
        memcpy(a.sun_path + 1, name, strlen(name));
        len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + 1 + strlen(name));
    } else {
        strcpy(a.sun_path, name);
        len = sizeof a;
    }
    assert_int_equal(bind(fd, (struct sockaddr *)&a, len), 0);
    return fd;
}

typedef struct seen {
    int ready, stopping, watchdog, status;
    char last_status[128];
} seen;

/* Collects datagrams for ms milliseconds. */
static void collect(int fd, int ms, seen *s)
{
    int64_t end = mono_ms() + ms;
    for (;;) {
        int left = (int)(end - mono_ms());
        if (left <= 0)
            return;
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, left) <= 0)
            continue;
        char buf[512];
        ssize_t n = recv(fd, buf, sizeof buf - 1, 0);
        if (n <= 0)
            continue;
        buf[n] = '\0';
        for (char *line = strtok(buf, "\n"); line; line = strtok(NULL, "\n")) {
            if (strcmp(line, "READY=1") == 0)
                s->ready++;
            else if (strcmp(line, "STOPPING=1") == 0)
                s->stopping++;
            else if (strcmp(line, "WATCHDOG=1") == 0)
                s->watchdog++;
            else if (strncmp(line, "STATUS=", 7) == 0) {
                s->status++;
                snprintf(s->last_status, sizeof s->last_status, "%s", line + 7);
            }
        }
    }
}

static void test_notify_path_socket(void **state)
{
    (void)state;
    harness h;
    h_init(&h, PORT, NULL);
    char sock[256], env_sock[300];
    snprintf(sock, sizeof sock, "%s/notify.sock", h.dir);
    int fd = bind_socket(sock, 0);
    snprintf(env_sock, sizeof env_sock, "NOTIFY_SOCKET=%s", sock);
    const char *env[] = {env_sock, "WATCHDOG_USEC=400000", "AXYBD_DEBUG_STALL_MS=1500", NULL};
    h_spawn(&h, env);

    seen s = {0};
    collect(fd, 1500, &s);
    assert_int_equal(s.ready, 1);
    assert_true(s.status >= 1);
    assert_non_null(strstr(s.last_status, "0 pairs"));
    /* 200 ms ping period: about 7 in 1.5 s. */
    print_message("healthy: %d pings in 1.5 s\n", s.watchdog);
    assert_in_range(s.watchdog, 5, 10);

    /* Stall 1: the process is stopped. No ping while stopped; they resume after. */
    kill(h.pid, SIGSTOP);
    collect(fd, 100, &(seen){0}); /* one may have been in flight */
    seen stopped = {0};
    collect(fd, 1200, &stopped);
    assert_int_equal(stopped.watchdog, 0);
    kill(h.pid, SIGCONT);
    seen resumed = {0};
    collect(fd, 700, &resumed);
    assert_true(resumed.watchdog >= 2);

    /* Stall 2: the loop blocks inside an iteration for 1.5 s (SIGUSR1 test hook). */
    kill(h.pid, SIGUSR1);
    collect(fd, 100, &(seen){0});
    seen stalled = {0};
    collect(fd, 1200, &stalled);
    assert_int_equal(stalled.watchdog, 0);
    seen after = {0};
    collect(fd, 900, &after);
    assert_true(after.watchdog >= 2);

    /* The STATUS follows the pair count. */
    for (int k = 0; k < 2; k++)
        h_station(&h, k, 0.6, 0.3, 200);
    seen st = {0};
    collect(fd, 1500, &st);
    assert_non_null(strstr(st.last_status, "2 pairs"));

    int rc = h_stop(&h, SIGTERM);
    seen bye = {0};
    collect(fd, 200, &bye);
    assert_int_equal(bye.stopping, 1);
    assert_true(WIFEXITED(rc) && WEXITSTATUS(rc) == 0);
    close(fd);
    h_cleanup(&h);
}

static void test_notify_abstract_socket(void **state)
{
    (void)state;
    harness h;
    h_init(&h, PORT + 1, NULL);
    char name[64], env_sock[100];
    snprintf(name, sizeof name, "axybd-test-%d", (int)getpid());
    int fd = bind_socket(name, 1);
    snprintf(env_sock, sizeof env_sock, "NOTIFY_SOCKET=@%s", name);
    /* A watchdog for another process is not ours: no pings then. */
    const char *env[] = {env_sock, "WATCHDOG_USEC=200000", "WATCHDOG_PID=1", NULL};
    h_spawn(&h, env);
    seen s = {0};
    collect(fd, 1500, &s);
    assert_int_equal(s.ready, 1);
    assert_int_equal(s.watchdog, 0);
    h_stop(&h, SIGINT);
    collect(fd, 200, &s);
    assert_int_equal(s.stopping, 1);
    close(fd);
    h_cleanup(&h);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_notify_path_socket),
        cmocka_unit_test(test_notify_abstract_socket),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
