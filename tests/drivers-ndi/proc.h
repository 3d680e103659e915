/* Test helpers: child processes with a readable stdout, line reading with a deadline. */
#ifndef AXYB_TEST_NDI_PROC_H
#define AXYB_TEST_NDI_PROC_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

typedef struct child {
    pid_t pid;
    int out; /* its stdout, non-blocking */
    char buf[65536];
    size_t len;
} child;

/* argv[0] is a path. Returns 0 or -1. stderr is inherited (the test log shows it). */
int child_start(child *c, char *const argv[]);
/* Reads one line (without the newline) into line, waiting up to timeout_ms. 1, 0 on timeout,
 * -1 at EOF. */
int child_line(child *c, char *line, size_t cap, int timeout_ms);
/* SIGTERM, wait; returns the exit status (or 128 + signal). */
int child_stop(child *c);
/* SIGTERM only (read the rest of its stdout, then child_wait). 0 or -1. */
int child_stop_signal(child *c);
int child_wait(child *c, int timeout_ms);
int64_t test_mono_us(void);
/* $AXYB_BINARY_DIR/rel */
const char *test_bin(const char *rel, char *buf, size_t cap);

#endif
