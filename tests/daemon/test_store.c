/* Pair store: bounds, exact round trip, atomic writes, reload, and corrupt files: a clear error
 * naming file and line, the previous good generation loaded, the bad file kept aside. */
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "store.h"

static char dir[64];

static int setup(void **state)
{
    (void)state;
    strcpy(dir, "/tmp/axybd-store-XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

static station_pair make_pair(int k)
{
    station_pair p;
    memset(&p, 0, sizeof p);
    p.t_start = 1700000000000000LL + k * 3000000LL;
    p.t_end = p.t_start + 1000000;
    p.num_joints = 6;
    for (int j = 0; j < 6; j++)
        p.q[j] = 0.1 * k + j / 3.0; /* thirds: not exact in binary */
    p.position[0] = 100.0 / 3 + k;
    p.position[1] = -2.0 / 7;
    p.position[2] = 800.125;
    double w = 0.1 * k;
    p.orientation[0] = cos(w);
    p.orientation[3] = sin(w);
    p.joint_samples = 250;
    p.tracker_samples = 200;
    p.tracker_visible = 198;
    p.spread_pos = 0.25;
    p.spread_rot = 1e-4;
    p.error_rms = -1;
    return p;
}

static void path_of(char *out, size_t n, const char *name)
{
    snprintf(out, n, "%s/%s", dir, name);
}

static int exists(const char *name)
{
    char p[128];
    path_of(p, sizeof p, name);
    struct stat sb;
    return stat(p, &sb) == 0;
}

static void write_text(const char *name, const char *text)
{
    char p[128];
    path_of(p, sizeof p, name);
    FILE *f = fopen(p, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
}

static void test_bounded_add_drop(void **state)
{
    (void)state;
    store *s = store_create(dir, 3);
    for (int k = 0; k < 3; k++)
        assert_int_equal(
            store_add(s,
                      &(station_pair){.num_joints = 1, .t_start = k, .orientation = {1, 0, 0, 0}}),
            0);
    assert_int_equal(
        store_add(s, &(station_pair){.num_joints = 1, .t_start = 3, .orientation = {1, 0, 0, 0}}),
        1);
    assert_int_equal(store_count(s), 3);
    assert_int_equal(store_get(s, 0)->t_start, 1); /* the oldest went */
    /* Dropping excludes, never removes; undropping takes it back. */
    assert_int_equal(store_exclude(s, 1, 1), 0);
    assert_int_equal(store_count(s), 3);
    assert_int_equal(store_excluded(s), 1);
    assert_int_equal(store_get(s, 1)->t_start, 2);
    assert_int_equal(store_get(s, 1)->excluded, 1);
    assert_int_equal(store_exclude(s, 5, 1), -1);
    assert_int_equal(store_exclude(s, -1, 0), -1);
    assert_null(store_get(s, 3));
    char *text = store_to_json(s);
    assert_non_null(strstr(text, "\"excluded\": true"));
    store *r = store_create(dir, 3);
    char msg[256];
    assert_int_equal(store_from_json(r, text, strlen(text), "x", msg, sizeof msg), 0);
    free(text);
    assert_int_equal(store_excluded(r), 1);
    assert_int_equal(store_get(r, 1)->excluded, 1);
    assert_int_equal(store_get(r, 0)->excluded, 0);
    store_destroy(r);
    assert_int_equal(store_exclude(s, 1, 0), 0);
    assert_int_equal(store_excluded(s), 0);
    assert_int_equal(store_exclude(s, 1, 1), 0);
    store_set_max(s, 1);
    assert_int_equal(store_count(s), 1);
    assert_int_equal(store_get(s, 0)->t_start, 3); /* the newest stays */
    store_clear(s);
    assert_int_equal(store_count(s), 0);
    store_destroy(s);
}

/* RESET's archive: the pairs as pairs.json has them, under a name no earlier archive has. */
static void test_archive_unique(void **state)
{
    (void)state;
    store *s = store_create(dir, 10);
    for (int k = 0; k < 4; k++)
        store_add(s, &(station_pair){.num_joints = 1, .t_start = k, .orientation = {1, 0, 0, 0}});
    char a[4608], b[4608], msg[512];
    assert_int_equal(store_archive(s, a, sizeof a, msg, sizeof msg), 0);
    store_add(s, &(station_pair){.num_joints = 1, .t_start = 9, .orientation = {1, 0, 0, 0}});
    assert_int_equal(store_archive(s, b, sizeof b, msg, sizeof msg), 0);
    print_message("archives: %s, %s\n", a, b);
    assert_string_not_equal(a, b);
    assert_non_null(strstr(a, "/archive/pairs-"));
    int counts[2];
    const char *paths[2] = {a, b};
    for (int i = 0; i < 2; i++) {
        const char *slash = strrchr(paths[i], '/');
        char sub[4608];
        snprintf(sub, sizeof sub, "%.*s", (int)(slash - paths[i]), paths[i]);
        size_t len;
        char *text = store_read_file(sub, slash + 1, &len, msg, sizeof msg);
        assert_non_null(text);
        store *r = store_create(dir, 10);
        assert_int_equal(store_from_json(r, text, len, paths[i], msg, sizeof msg), 0);
        counts[i] = store_count(r);
        store_destroy(r);
        free(text);
    }
    assert_int_equal(counts[0], 4);
    assert_int_equal(counts[1], 5);
    store_destroy(s);
}

static void test_save_reload_exact(void **state)
{
    (void)state;
    char msg[512];
    store *s = store_create(dir, 10);
    assert_int_equal(store_load(s, msg, sizeof msg), 0); /* fresh directory: empty, no error */
    assert_int_equal(store_count(s), 0);
    for (int k = 0; k < 5; k++)
        store_add(s, &(station_pair){0});
    store_clear(s);
    for (int k = 0; k < 5; k++) {
        station_pair p = make_pair(k);
        store_add(s, &p);
    }
    assert_int_equal(store_save(s, msg, sizeof msg), 0);
    assert_false(exists("pairs.json.tmp")); /* nothing half-written left behind */
    store_destroy(s);

    store *r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 0);
    assert_int_equal(store_count(r), 5);
    for (int k = 0; k < 5; k++) {
        station_pair p = make_pair(k);
        const station_pair *q = store_get(r, k);
        /* Bit-exact: 17 significant digits survive the text round trip. */
        assert_memory_equal(q->q, p.q, sizeof p.q);
        assert_memory_equal(q->position, p.position, sizeof p.position);
        assert_memory_equal(q->orientation, p.orientation, sizeof p.orientation);
        assert_int_equal(q->t_start, p.t_start);
        assert_int_equal(q->t_end, p.t_end);
        assert_int_equal(q->num_joints, 6);
        assert_int_equal(q->tracker_visible, 198);
        assert_true(q->error_rms == -1);
    }
    store_destroy(r);
}

/* After an archive (a drift, drift.c), pairs.json starts a new history: no .bak of the archived
 * pairs is left for a corrupt pairs.json to fall back to at the next start. */
static void test_save_restart_drops_backup(void **state)
{
    (void)state;
    char msg[512];
    store *s = store_create(dir, 10);
    for (int k = 0; k < 5; k++) {
        station_pair p = make_pair(k);
        store_add(s, &p);
    }
    assert_int_equal(store_save(s, msg, sizeof msg), 0);
    assert_int_equal(store_save(s, msg, sizeof msg), 0);
    assert_true(exists("pairs.json.bak"));
    store_clear(s);
    station_pair p = make_pair(7);
    store_add(s, &p);
    assert_int_equal(store_save_restart(s, msg, sizeof msg), 0);
    assert_false(exists("pairs.json.bak"));
    assert_false(exists("pairs.json.tmp"));
    store_destroy(s);
    store *r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 0);
    assert_int_equal(store_count(r), 1);
    assert_memory_equal(store_get(r, 0)->q, p.q, sizeof p.q);
    /* The next ordinary save keeps the new generation as .bak again. */
    assert_int_equal(store_save(r, msg, sizeof msg), 0);
    assert_true(exists("pairs.json.bak"));
    store_destroy(r);
}

static void test_atomic_write_keeps_old_on_failure(void **state)
{
    (void)state;
    char msg[512];
    store *s = store_create(dir, 10);
    station_pair p = make_pair(1);
    store_add(s, &p);
    assert_int_equal(store_save(s, msg, sizeof msg), 0);
    /* The temp file's name is taken by a directory: the write fails, pairs.json is untouched. */
    char tmp[128];
    path_of(tmp, sizeof tmp, "pairs.json.tmp");
    assert_int_equal(mkdir(tmp, 0700), 0);
    store_add(s, &p);
    assert_int_equal(store_save(s, msg, sizeof msg), -1);
    assert_non_null(strstr(msg, "pairs.json.tmp"));
    rmdir(tmp);
    store *r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 0);
    assert_int_equal(store_count(r), 1);
    store_destroy(r);
    /* A stale temp file from a crash mid-write is ignored. */
    write_text("pairs.json.tmp", "{\"format\": \"axybd-pa");
    r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 0);
    assert_int_equal(store_count(r), 1);
    store_destroy(r);
    store_destroy(s);
}

static void test_corrupt_file_falls_back(void **state)
{
    (void)state;
    char msg[1024];
    store *s = store_create(dir, 10);
    station_pair p0 = make_pair(0), p1 = make_pair(1);
    store_add(s, &p0);
    assert_int_equal(store_save(s, msg, sizeof msg), 0); /* generation 1: one pair */
    store_add(s, &p1);
    assert_int_equal(store_save(s, msg, sizeof msg), 0); /* generation 2: two pairs */
    assert_true(exists("pairs.json.bak"));
    store_destroy(s);

    /* Torn or hand-damaged: a JSON syntax error on line 3. */
    write_text("pairs.json", "{\n \"format\": \"axybd-pairs\",\n \"pairs\": [ oops\n");
    store *r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 1);
    print_message("%s\n", msg);
    assert_non_null(strstr(msg, "pairs.json:3:"));
    assert_non_null(strstr(msg, "loaded pairs.json.bak"));
    assert_int_equal(store_count(r), 1); /* the previous good generation */
    assert_memory_equal(store_get(r, 0)->position, p0.position, sizeof p0.position);
    assert_true(exists("pairs.json.corrupt")); /* kept aside, not destroyed */
    /* Saving again works and does not touch the corrupt file. */
    assert_int_equal(store_save(r, msg, sizeof msg), 0);
    assert_true(exists("pairs.json.corrupt"));
    store_destroy(r);

    /* Valid JSON, wrong content: the pair and the field are named. */
    write_text("pairs.json",
               "{\"format\": \"axybd-pairs\", \"version\": 1, \"pairs\": [{\"t_start\": "
               "1, \"t_end\": 2, \"joints\": [0.1, \"x\"]}]}");
    r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), 1);
    assert_non_null(strstr(msg, "pair 0: joints must be"));
    /* Kept under a new name: the earlier .corrupt (the syntax error) is still what it was. */
    assert_non_null(strstr(msg, "kept as pairs.json.corrupt.2"));
    assert_true(exists("pairs.json.corrupt.2"));
    size_t len;
    char *first = store_read_file(dir, "pairs.json.corrupt", &len, msg, sizeof msg);
    assert_non_null(first);
    assert_non_null(strstr(first, "oops"));
    free(first);
    store_destroy(r);

    /* Not unit quaternions, foreign JSON: refused with the reason. */
    r = store_create(dir, 10);
    assert_int_equal(store_from_json(r, "[1,2]", 5, "x.json", msg, sizeof msg), -1);
    assert_non_null(strstr(msg, "x.json: not an axybd pair file"));
    const char *nonunit =
        "{\"format\": \"axybd-pairs\", \"pairs\": [{\"t_start\": 1, \"t_end\": 2, "
        "\"joints\": [0.1], \"tracker_position\": [1,2,3], "
        "\"tracker_orientation\": [1,1,0,0], \"joint_samples\": 1, "
        "\"tracker_samples\": 1, \"tracker_visible\": 1, \"spread_pos\": 0, "
        "\"spread_rot\": 0, \"error_rms\": 0}]}";
    assert_int_equal(store_from_json(r, nonunit, strlen(nonunit), "y.json", msg, sizeof msg), -1);
    assert_non_null(strstr(msg, "y.json: pair 0: tracker_orientation is not a unit quaternion"));
    store_destroy(r);

    /* Both generations bad: an error, an empty store, both files still on disk. */
    write_text("pairs.json", "garbage");
    write_text("pairs.json.bak", "more garbage");
    r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), -1);
    print_message("%s\n", msg);
    assert_non_null(strstr(msg, "backup also unreadable"));
    assert_int_equal(store_count(r), 0);
    assert_true(exists("pairs.json.corrupt"));
    assert_true(exists("pairs.json.corrupt.2"));
    assert_true(exists("pairs.json.corrupt.3"));
    /* The bad backup is kept aside too: the next save would link pairs.json over it. */
    assert_true(exists("pairs.json.bak.corrupt"));
    assert_false(exists("pairs.json.bak"));
    store_destroy(r);
}

/* A state file that cannot be read (here: a directory where pairs.json should be; as root,
 * permissions would not stop the test) is not corrupt: -2, and nothing is moved or renamed. */
static void test_unreadable_is_not_corrupt(void **state)
{
    (void)state;
    char msg[1024], path[128];
    store *s = store_create(dir, 10);
    station_pair p0 = make_pair(0);
    store_add(s, &p0);
    assert_int_equal(store_save(s, msg, sizeof msg), 0);
    assert_int_equal(store_save(s, msg, sizeof msg), 0); /* pairs.json and .bak */
    store_destroy(s);
    path_of(path, sizeof path, "pairs.json");
    assert_int_equal(unlink(path), 0);
    assert_int_equal(mkdir(path, 0700), 0);
    store *r = store_create(dir, 10);
    assert_int_equal(store_load(r, msg, sizeof msg), -2);
    print_message("%s\n", msg);
    assert_non_null(strstr(msg, "pairs.json"));
    assert_int_equal(store_count(r), 0);
    assert_false(exists("pairs.json.corrupt"));
    assert_true(exists("pairs.json.bak"));
    store_destroy(r);
}

static void test_write_read_file(void **state)
{
    (void)state;
    char msg[512];
    char sub[128];
    snprintf(sub, sizeof sub, "%s/sub", dir); /* created on first write */
    assert_int_equal(store_write_file(sub, "calibration.json", "{}\n", 3, 0, msg, sizeof msg), 0);
    size_t len;
    char *t = store_read_file(sub, "calibration.json", &len, msg, sizeof msg);
    assert_non_null(t);
    assert_int_equal(len, 3);
    assert_string_equal(t, "{}\n");
    free(t);
    assert_null(store_read_file(sub, "absent.json", &len, msg, sizeof msg));
    assert_string_equal(msg, ""); /* absent is not an error */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_bounded_add_drop, setup, teardown),
        cmocka_unit_test_setup_teardown(test_save_reload_exact, setup, teardown),
        cmocka_unit_test_setup_teardown(test_save_restart_drops_backup, setup, teardown),
        cmocka_unit_test_setup_teardown(test_archive_unique, setup, teardown),
        cmocka_unit_test_setup_teardown(test_atomic_write_keeps_old_on_failure, setup, teardown),
        cmocka_unit_test_setup_teardown(test_corrupt_file_falls_back, setup, teardown),
        cmocka_unit_test_setup_teardown(test_write_read_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unreadable_is_not_corrupt, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
