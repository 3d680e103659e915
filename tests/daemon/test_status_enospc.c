/* Status after the state directory fills up (a 256 KiB tmpfs, ENOSPC): "error" with the cause in
 * last_error; once space is back and a save succeeds, both clear; before, last_error kept the
 * ENOSPC text for good. Real axybd, real LCM on loopback. Mounting the tmpfs needs root
 * (CAP_SYS_ADMIN): where a probe mount fails the program says why and exits 77, which CTest
 * reports as skipped (SKIP_RETURN_CODE), not as passed. Apart from test_status.c so that the
 * other status case still runs there. */
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "harness.h"

#define PORT_ENOSPC 7956

/* The harness lives here so that the teardown stops axybd (and removes the directory) even
 * when an assertion ended the test early: an orphaned axybd would hold ctest's output pipe. */
static harness h;
static int h_live;

static int stop_daemon(void **state)
{
    (void)state;
    if (h_live)
        h_cleanup(&h);
    h_live = 0;
    return 0;
}

static char mounted[192]; /* unmounted by the teardown even when an assertion failed */

static int unmount_state(void **state)
{
    (void)state;
    if (h_live && h.pid > 0)
        h_stop(&h, SIGKILL); /* its files on the tmpfs would keep it busy */
    if (mounted[0] != '\0' && umount(mounted) != 0)
        print_message("could not unmount %s: %s\n", mounted, strerror(errno));
    mounted[0] = '\0';
    return stop_daemon(state);
}

static int fill(const char *path)
{
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0)
        return -1;
    static char block[4096];
    while (write(fd, block, sizeof block) > 0) {
    }
    int full = errno == ENOSPC;
    close(fd);
    return full ? 0 : -1;
}

static void test_enospc_clears_after_recovery(void **state)
{
    (void)state;
    h_init(&h, PORT_ENOSPC, NULL);
    h_live = 1;
    assert_int_equal(mkdir(h.state, 0750), 0);
    /* main's probe mounted one: failing now is a failure, not a skip. */
    if (mount("tmpfs", h.state, "tmpfs", 0, "size=256k,mode=0750") != 0)
        fail_msg("cannot mount a tmpfs on %s: %s", h.state, strerror(errno));
    snprintf(mounted, sizeof mounted, "%s", h.state);
    char filler[256];
    snprintf(filler, sizeof filler, "%s/filler", h.state);
    assert_int_equal(fill(filler), 0);

    h_spawn(&h, NULL);
    assert_int_equal(h_wait_status(&h, 5000), 0);
    h_station(&h, 0, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 1, 5000), 0);
    assert_int_equal(h_wait_status(&h, 2000), 0);
    print_message("disk full: state %s, last_error '%s'\n", h.status->state, h.status->last_error);
    assert_string_equal(h.status->state, "error");
    assert_non_null(strstr(h.status->last_error, "No space left on device"));

    assert_int_equal(unlink(filler), 0); /* space is back */
    h_station(&h, 1, 0.6, 0.3, 200);
    assert_int_equal(h_wait_pairs(&h, 2, 5000), 0);
    assert_int_equal(h_wait_status(&h, 2000), 0);
    print_message("space back: state %s, last_error '%s'\n", h.status->state, h.status->last_error);
    assert_string_not_equal(h.status->state, "error");
    assert_null(strstr(h.status->last_error, "No space"));
    int stop = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(stop) && WEXITSTATUS(stop) == 0);
    char path[256];
    snprintf(path, sizeof path, "%s/pairs.json", h.state);
    assert_int_equal(access(path, R_OK), 0);
}

/* 0 when a tmpfs can be mounted here, else -1 with the reason in why. */
static int can_mount_tmpfs(char *why, size_t len)
{
    char dir[] = "/tmp/axyb-test-tmpfs-XXXXXX";
    if (mkdtemp(dir) == NULL) {
        snprintf(why, len, "mkdtemp: %s", strerror(errno));
        return -1;
    }
    int rc = mount("tmpfs", dir, "tmpfs", 0, "size=64k");
    if (rc != 0)
        snprintf(why, len, "cannot mount a tmpfs (%s; needs root)", strerror(errno));
    else if (umount(dir) != 0)
        print_message("could not unmount %s: %s\n", dir, strerror(errno));
    rmdir(dir);
    return rc;
}

int main(void)
{
    char why[160];
    if (can_mount_tmpfs(why, sizeof why) != 0) {
        printf("SKIPPED: %s\n", why);
        return 77;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_enospc_clears_after_recovery, unmount_state),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
