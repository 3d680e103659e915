/* A state directory that cannot be read at start (chmod 000, axybd run as an unprivileged user)
 * is not a corrupt one: axybd must refuse to start (exit non-zero, before READY), leave every
 * file as it was, and start normally with all pairs once the directory is readable again.
 * Before the fix it logged "kept as pairs.json.corrupt" (the rename had failed), reported READY
 * with 0 pairs and later overwrote pairs.json and its .bak. Real axybd, real LCM on loopback. */
#include <grp.h>
#include <pwd.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "harness.h"
#include "store.h"

#define PORT 7950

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

static int pairs_in(const char *dir, const char *name)
{
    size_t len;
    char msg[512];
    char *text = store_read_file(dir, name, &len, msg, sizeof msg);
    if (text == NULL)
        return -1;
    store *s = store_create(dir, 1000);
    int n = store_from_json(s, text, len, name, msg, sizeof msg) == 0 ? store_count(s) : -1;
    store_destroy(s);
    free(text);
    return n;
}

static station_pair make_pair(int k)
{
    station_pair p;
    memset(&p, 0, sizeof p);
    p.t_start = 1700000000000000LL + k * 3000000LL;
    p.t_end = p.t_start + 1000000;
    p.num_joints = 6;
    h_station_q(k, p.q);
    p.position[0] = 1000 + k;
    p.position[2] = 500;
    p.orientation[0] = 1;
    p.joint_samples = p.tracker_samples = p.tracker_visible = 100;
    return p;
}

static int file_contains(const char *path, const char *what)
{
    FILE *f = fopen(path, "r");
    if (f == NULL)
        return 0;
    static char buf[1 << 16];
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    return strstr(buf, what) != NULL;
}

static void test_unreadable_state_stops_start(void **state)
{
    (void)state;
    h_init(&h, PORT, NULL);
    h_live = 1;
    assert_int_equal(chmod(h.dir, 0755), 0); /* mkdtemp's 0700 would stop nobody already */

    /* 16 pairs in pairs.json, 15 in its .bak, as axybd writes them. */
    char msg[512];
    store *s = store_create(h.state, 200);
    for (int k = 0; k < 16; k++) {
        station_pair p = make_pair(k);
        store_add(s, &p);
        if (k >= 14)
            assert_int_equal(store_save(s, msg, sizeof msg), 0);
    }
    store_destroy(s);
    assert_int_equal(pairs_in(h.state, "pairs.json"), 16);
    assert_int_equal(pairs_in(h.state, "pairs.json.bak"), 15);
    char cmd[512];
    snprintf(cmd, sizeof cmd, "chown -R nobody:nogroup '%s'", h.state);
    assert_int_equal(system(cmd), 0);
    assert_int_equal(chmod(h.state, 0), 0);

    h_spawn_as(&h, NULL, "nobody", "nogroup");
    int st = h_wait_exit(&h, 10000);
    if (st == -1)
        fail_msg("axybd kept running with an unreadable state directory (see %s)", h.log);
    assert_true(WIFEXITED(st));
    assert_int_not_equal(WEXITSTATUS(st), 0);
    assert_true(file_contains(h.log, "cannot be read: not starting"));
    assert_true(file_contains(h.log, h.state));
    assert_false(file_contains(h.log, "axybd ready"));

    /* Nothing was touched: same pairs, no .corrupt. */
    assert_int_equal(chmod(h.state, 0750), 0);
    assert_int_equal(pairs_in(h.state, "pairs.json"), 16);
    assert_int_equal(pairs_in(h.state, "pairs.json.bak"), 15);
    char path[256];
    snprintf(path, sizeof path, "%s/pairs.json.corrupt", h.state);
    assert_int_not_equal(access(path, F_OK), 0);

    /* Readable again (as systemd's restart would find it): all 16 pairs are loaded. */
    h_spawn_as(&h, NULL, "nobody", "nogroup");
    if (h_wait_pairs(&h, 16, 10000) != 0)
        fail_msg("the restarted axybd did not report the 16 pairs (see %s)", h.log);
    assert_int_equal(h.status->pairs, 16);
    int stop = h_stop(&h, SIGTERM);
    assert_true(WIFEXITED(stop) && WEXITSTATUS(stop) == 0);
    assert_int_equal(pairs_in(h.state, "pairs.json"), 16);
}

int main(void)
{
    /* Dropping to nobody:nogroup needs root and both names: without them the program says why
     * and exits 77, which CTest reports as skipped (SKIP_RETURN_CODE), not as passed. */
    if (geteuid() != 0 || getpwnam("nobody") == NULL || getgrnam("nogroup") == NULL) {
        printf("SKIPPED: needs root and the user nobody, group nogroup (axybd is dropped to "
               "them)\n");
        return 77;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_teardown(test_unreadable_state_stops_start, stop_daemon),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
