/* The tests' child processes (axybd, the simulators, the bridges, the tools) die with the test:
 * a test killed by CTest's timeout, by a signal or by a crash must not leave axybd or a
 * simulator running, holding the test's LCM port, its pty or CTest's output pipe.
 *
 * Every spawn helper under tests/ forks through here, or calls test_die_with_parent() in its
 * child between fork() and exec. posix_spawn cannot: it runs no code in the child. */
#ifndef AXYB_TEST_SPAWN_H
#define AXYB_TEST_SPAWN_H

#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

/* In the child, after fork() (parent: the test's getpid() taken before the fork): SIGKILL when
 * the test dies. The test may have died between fork() and prctl() - then no signal will ever
 * come, and getppid() is no longer the test (the child was reparented): exit at once. The
 * signal follows the *thread* that forked, not the process; the tests fork from the thread that
 * runs them, which lives as long as the test. A change of credentials clears the setting (a
 * set-user-ID program, setuid()): call it after those. Async-signal-safe. */
static inline void test_die_with_parent(pid_t parent)
{
    if (prctl(PR_SET_PDEATHSIG, SIGKILL) != 0 || getppid() != parent)
        _exit(127);
}

/* fork and execve(path, argv, envp), the child dying with the test. in, out, err: descriptors
 * to become its 0, 1 and 2 (-1: inherited; the caller opens them O_CLOEXEC and closes them after
 * the call). The child starts with no signal blocked (a test's blocked signals must not stay
 * blocked in axybd). Returns the pid, or -1 with errno set when fork or the exec failed (the
 * exec's errno comes back through a close-on-exec pipe, as posix_spawn reports it). */
static inline pid_t test_spawn(const char *path, char *const argv[], char *const envp[], int in,
                               int out, int err)
{
    int ep[2];
    if (pipe2(ep, O_CLOEXEC) != 0)
        return -1;
    const pid_t parent = getpid();
    pid_t pid = fork();
    if (pid < 0) {
        int e = errno;
        close(ep[0]);
        close(ep[1]);
        errno = e;
        return -1;
    }
    if (pid == 0) {
        close(ep[0]);
        test_die_with_parent(parent);
        sigset_t none;
        sigemptyset(&none);
        sigprocmask(SIG_SETMASK, &none, NULL);
        if ((in >= 0 && dup2(in, 0) < 0) || (out >= 0 && dup2(out, 1) < 0) ||
            (err >= 0 && dup2(err, 2) < 0)) {
            int e = errno;
            (void)!write(ep[1], &e, sizeof e);
            _exit(127);
        }
        execve(path, argv, envp);
        int e = errno;
        (void)!write(ep[1], &e, sizeof e);
        _exit(127);
    }
    close(ep[1]);
    int e = 0;
    ssize_t n;
    do
        n = read(ep[0], &e, sizeof e);
    while (n < 0 && errno == EINTR);
    close(ep[0]);
    if (n == (ssize_t)sizeof e) { /* the exec failed: the child has exited */
        waitpid(pid, NULL, 0);
        errno = e;
        return -1;
    }
    return pid;
}

/* test_spawn with 0 read from in_path (NULL: /dev/null), 1 and 2 written to out_path and
 * err_path (created or truncated, mode 0600). -1 with errno when a file or the spawn failed. */
static inline pid_t test_spawn_files(const char *path, char *const argv[], char *const envp[],
                                     const char *in_path, const char *out_path,
                                     const char *err_path)
{
    int in = open(in_path != NULL ? in_path : "/dev/null", O_RDONLY | O_CLOEXEC);
    int out = open(out_path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    int err = open(err_path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    pid_t pid = -1;
    if (in >= 0 && out >= 0 && err >= 0)
        pid = test_spawn(path, argv, envp, in, out, err);
    int e = errno;
    if (in >= 0)
        close(in);
    if (out >= 0)
        close(out);
    if (err >= 0)
        close(err);
    errno = e;
    return pid;
}

#endif
