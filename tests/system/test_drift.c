/* System test of the drift watch (issue 12): axybd and axyb-sim-cell over real LCM. The cell
 * calibrates on 6 stations, then the tracker (DRIFT_SCENARIO 0) or the tool (1) is bumped by
 * 1 mm / 0.1 deg and 7 more stations follow. The drift must be raised at the 2nd station after
 * the bump (the archive holds the 6 steady pairs, none of them failing, and the 2 failing ones),
 * status must say "drift" and name the side, and the re-calibration from the stations after the
 * bump must carry recalibration = true and converge to the moved truth, computed here from the
 * bump's definition, not taken from the simulator. A restart of axybd on the same state
 * directory must come back as that re-calibration (the note and the post-drift pairs only).
 *
 * DRIFT_SCENARIO 2 (drift_restart): axybd is stopped after the drift is raised and before the
 * stations after the bump can re-calibrate (two of them, min_pairs 3). Its restart must come
 * back in the drift (status "drift" naming the side, no calibration published), and a second
 * run of the moved cell must re-calibrate with the note; drift.json, which carried the drift
 * across the restart, is gone then. */
#include <dirent.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "simcell.h"
#include "store.h"
#include "syshelp.h"

#define DEG (M_PI / 180.0)

/* 1.000 mm and 0.100 deg: |(0.6, -0.48, 0.64)| = 1, |(0, -0.08, 0.06)| = 0.1. */
static const double BUMP[6] = {0.6, -0.48, 0.64, 0.0, -0.08, 0.06};
#define BUMP_ARG "0.6,-0.48,0.64,0,-0.08,0.06"

typedef struct scenario {
    const char *name;
    int port;
    const char *seed;
    const char *option; /* --bump or --tool-bump */
    const char *side;   /* what last_error must name */
} scenario;

static const scenario scenarios[] = {
    {"drift_base", 7731, "21", "--bump", "BASE moved"},
    {"drift_tool", 7732, "22", "--tool-bump", "TOOL moved"},
    {"drift_restart", 7733, "23", "--bump", "BASE moved"},
};
static const scenario *S = &scenarios[DRIFT_SCENARIO];

#define PRE      6 /* stations before the bump */
#define STATIONS 13
#define DWELL    1.5
#define MOVE     1.0

typedef struct watch {
    int drift_seen; /* a status said "drift" */
    char drift_error[512];
    int alarms;
    int recal_received; /* calibrations with recalibration = true */
    char recal_text[400];
    int last_recal;
} watch;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    if (strcmp(m->state, "drift") == 0 && !w->drift_seen) {
        w->drift_seen = 1;
        snprintf(w->drift_error, sizeof w->drift_error, "%s", m->last_error);
    }
    w->alarms = m->drift_alarms;
}

static void on_cal(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                   void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    w->last_recal = m->recalibration;
    if (m->recalibration) {
        w->recal_received++;
        snprintf(w->recal_text, sizeof w->recal_text, "%s", m->drift);
    }
}

/* D = Trans(x,y,z) Rz(rz) Ry(ry) Rx(rx), from the definition. */
static void bump_of(const double v[6], axyb_transform *D)
{
    const double ex[3] = {1, 0, 0}, ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    axyb_transform a, b, c, ab;
    memset(&a, 0, sizeof a);
    b = c = a;
    axyb_rotation_from_axis_angle(ez, v[5] * DEG, a.R);
    axyb_rotation_from_axis_angle(ey, v[4] * DEG, b.R);
    axyb_rotation_from_axis_angle(ex, v[3] * DEG, c.R);
    axyb_transform_compose(&a, &b, &ab);
    axyb_transform_compose(&ab, &c, D);
    memcpy(D->t, v, 3 * sizeof(double));
}

static char *read_text(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    *len = fread(t, 1, (size_t)n, f);
    t[*len] = '\0';
    fclose(f);
    return t;
}

/* The archive's one pairs-*.json and calibration-*.json. */
static void find_archive(const char *dir, char *pairs, char *cal, size_t len)
{
    char adir[700];
    snprintf(adir, sizeof adir, "%.600s/archive", dir);
    pairs[0] = cal[0] = '\0';
    DIR *d = opendir(adir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strncmp(e->d_name, "pairs-", 6) == 0)
            snprintf(pairs, len, "%.600s/%.190s", adir, e->d_name);
        if (strncmp(e->d_name, "calibration-", 12) == 0)
            snprintf(cal, len, "%.600s/%.190s", adir, e->d_name);
    }
    closedir(d);
}

static void test_drift(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700];
    sys_tmpdir(S->name, dir, sizeof dir);
    sys_url(S->port, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    sys_write_config(cfg, url, dir,
                     "[station]\nsettle_time = 0.6\n\n[solve]\nmethod = auto\nmin_pairs = 3\n\n"
                     "[drift]\nenabled = true\nalpha = 0.001\nconsecutive = 2\n");

    /* The truth before and after, from the definition (simcell.h's defaults are eq. (41)). */
    simcell_config truth;
    simcell_config_default(&truth);
    axyb_transform D, Di, base = truth.base_in_world, tool = truth.tool_in_flange;
    bump_of(BUMP, &D);
    axyb_transform_inverse(&D, &Di);
    if (strcmp(S->option, "--bump") == 0)
        axyb_transform_compose(&Di, &truth.base_in_world, &base); /* BASE' = D^-1 BASE */
    else
        axyb_transform_compose(&truth.tool_in_flange, &D, &tool); /* TOOL' = TOOL D */

    sys_listener l;
    assert_int_equal(sys_listen(&l, url), 0);
    watch w;
    memset(&w, 0, sizeof w);
    axyb_daemon_status_t_subscription_t *ss =
        axyb_daemon_status_t_subscribe(l.lcm, "AXYB_STATUS", on_status, &w);
    axyb_calibration_t_subscription_t *cs =
        axyb_calibration_t_subscribe(l.lcm, "AXYB_CALIBRATION", on_cal, &w);

    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l, 1.0, 0);

    /* The bump in the middle of the move after station PRE - 1. */
    char stations[16], at[32];
    snprintf(stations, sizeof stations, "%d", STATIONS);
    snprintf(at, sizeof at, "%g", PRE * (DWELL + MOVE) - MOVE / 2);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        (char *)S->seed,
                        "--stations",
                        stations,
                        "--dwell",
                        "1.5",
                        "--move",
                        "1.0",
                        "--lcm-url",
                        url,
                        "--once",
                        "--bump-at",
                        at,
                        (char *)S->option,
                        BUMP_ARG,
                        NULL};
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);
    double plan = STATIONS * DWELL + (STATIONS - 1) * MOVE;
    sys_pump(&l, plan + 10.0, STATIONS - PRE);
    int sim_rc = sys_wait(sim, 10.0);
    sys_pump(&l, 1.5, 0);
    axyb_daemon_status_t_unsubscribe(l.lcm, ss);
    axyb_calibration_t_unsubscribe(l.lcm, cs);
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);

    double tp, tr, bp, br, tp0, bp0, tr0, br0;
    sys_errors(&l.cal.tool, &tool, &tp, &tr);
    sys_errors(&l.cal.base, &base, &bp, &br);
    sys_errors(&l.cal.tool, &truth.tool_in_flange, &tp0, &tr0);
    sys_errors(&l.cal.base, &truth.base_in_world, &bp0, &br0);
    char pairs_path[800], cal_path[800];
    find_archive(dir, pairs_path, cal_path, sizeof pairs_path);
    int archived = -1, archived_excluded = -1;
    if (pairs_path[0]) {
        size_t len;
        char *text = read_text(pairs_path, &len), why[300];
        store *st = store_create(dir, 100000);
        if (text && store_from_json(st, text, len, pairs_path, why, sizeof why) == 0) {
            archived = store_count(st);
            archived_excluded = store_excluded(st);
            /* Only the last two, the failing ones, are excluded: no steady station failed. */
            for (int i = 0; i < archived; i++)
                assert_int_equal(store_get(st, i)->excluded, i >= archived - 2);
        }
        store_destroy(st);
        free(text);
    }
    printf("[%s] drift status seen %d: \"%s\"; alarms %d; %d recalibrations, last %d pairs, "
           "\"%s\"; vs moved truth TOOL %.4f mm %.5f deg, BASE %.4f mm %.5f deg; vs the old "
           "truth TOOL %.4f mm, BASE %.4f mm; archive %s: %d pairs (%d excluded); sim rc %d, "
           "axybd rc %d\n",
           S->name, w.drift_seen, w.drift_error, w.alarms, w.recal_received, l.cal.num_pairs,
           w.recal_text, tp, tr, bp, br, tp0, bp0, pairs_path, archived, archived_excluded, sim_rc,
           daemon_rc);
    int ok = w.drift_seen && archived == PRE + 2 && w.recal_received > 0 && tp <= 0.1 &&
             bp <= 0.1 && tr <= 0.01 && br <= 0.01 && sim_rc == 0;
    if (!ok) {
        sys_dump(logd);
        sys_dump(logs);
    }
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    /* Flagged at the 2nd station after the bump: 6 steady pairs and the 2 failing ones. */
    assert_true(w.drift_seen);
    assert_int_equal(w.alarms, 1);
    assert_int_equal(archived, PRE + 2);
    assert_int_equal(archived_excluded, 2);
    assert_true(cal_path[0] != '\0'); /* the old calibration.json is archived, not deleted */
    assert_non_null(strstr(w.drift_error, S->side));
    assert_non_null(strstr(w.recal_text, S->side));
    /* The re-calibration: every post-bump station, converged to the moved truth and away from
     * the old one (the bump is 10 times the tolerance). */
    assert_true(w.recal_received > 0 && w.last_recal);
    assert_int_equal(l.cal.num_pairs, STATIONS - PRE);
    assert_true(tp <= 0.1 && bp <= 0.1 && tr <= 0.01 && br <= 0.01);
    assert_true(strcmp(S->option, "--bump") == 0 ? bp0 > 0.5 : tp0 > 0.5);
    assert_string_equal(l.status.state, "calibrated");

    /* calibration.json says so, and holds what was published. */
    char json_path[700];
    snprintf(json_path, sizeof json_path, "%s/calibration.json", dir);
    size_t len = 0;
    char *text = read_text(json_path, &len);
    assert_non_null(text);
    assert_non_null(strstr(text, "\"recalibration\": true"));
    assert_non_null(strstr(text, S->side));
    axyb_transform ftool, fbase;
    axyb_error err;
    axyb_status st = axyb_calibration_parse(text, len, &ftool, &fbase, &err);
    free(text);
    if (st != AXYB_OK)
        printf("calibration.json: %s\n", err.message);
    assert_int_equal(st, AXYB_OK);
    double d[4];
    sys_errors(&ftool, &l.cal.tool, &d[0], &d[1]);
    sys_errors(&fbase, &l.cal.base, &d[2], &d[3]);
    assert_true(d[0] < 1e-4 && d[2] < 1e-4 && d[1] < 1e-5 && d[3] < 1e-5);

    /* A restart with the same state directory comes back as the re-calibration it was: the
     * same drift text, solved from the post-drift pairs only (the archived ones stay in the
     * archive), and calibration.json rewritten with the note. */
    sys_listener l2;
    assert_int_equal(sys_listen(&l2, url), 0);
    watch w2;
    memset(&w2, 0, sizeof w2);
    ss = axyb_daemon_status_t_subscribe(l2.lcm, "AXYB_STATUS", on_status, &w2);
    cs = axyb_calibration_t_subscribe(l2.lcm, "AXYB_CALIBRATION", on_cal, &w2);
    daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l2, 20.0, 1); /* the restart's solve of the kept pairs */
    l2.status.received = 0;
    for (int i = 0; i < 100 && l2.cal.received > 0 && l2.status.received == 0; i++)
        sys_pump(&l2, 0.1, 0); /* and a status after it */
    axyb_daemon_status_t_unsubscribe(l2.lcm, ss);
    axyb_calibration_t_unsubscribe(l2.lcm, cs);
    sys_unlisten(&l2);
    daemon_rc = sys_stop(daemon, 10.0);
    find_archive(dir, pairs_path, cal_path, sizeof pairs_path);
    char adir[700];
    snprintf(adir, sizeof adir, "%.600s/archive", dir);
    int archives = 0;
    DIR *ad = opendir(adir);
    for (struct dirent *de; ad != NULL && (de = readdir(ad)) != NULL;)
        archives += strncmp(de->d_name, "pairs-", 6) == 0;
    if (ad != NULL)
        closedir(ad);
    printf("[%s] after the restart: %d calibrations, recalibration %d, %d pairs, \"%s\"; status "
           "%s; %d pair archives; axybd rc %d\n",
           S->name, l2.cal.received, w2.last_recal, l2.cal.num_pairs, w2.recal_text,
           l2.status.state, archives, daemon_rc);
    if (!(l2.cal.received > 0 && w2.last_recal && l2.cal.num_pairs == STATIONS - PRE))
        sys_dump(logd);
    assert_int_equal(daemon_rc, 0);
    assert_true(l2.cal.received > 0);
    assert_true(w2.last_recal);
    assert_int_equal(w2.recal_received, l2.cal.received); /* every one of them says so */
    assert_string_equal(w2.recal_text, w.recal_text);
    assert_int_equal(l2.cal.num_pairs, STATIONS - PRE);
    assert_string_equal(l2.status.state, "calibrated");
    assert_int_equal(archives, 1);
    text = read_text(json_path, &len);
    assert_non_null(text);
    assert_non_null(strstr(text, "\"recalibration\": true"));
    assert_non_null(strstr(text, S->side));
    free(text);
}

static int file_exists(const char *dir, const char *name)
{
    char path[800];
    snprintf(path, sizeof path, "%.600s/%s", dir, name);
    return access(path, F_OK) == 0;
}

static pid_t run_sim(const char *url, const char *seed, int stations, const char *bump_at,
                     const char *log)
{
    char n[16];
    snprintf(n, sizeof n, "%d", stations);
    char *argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                    "--seed",
                    (char *)seed,
                    "--stations",
                    n,
                    "--dwell",
                    "1.5",
                    "--move",
                    "1.0",
                    "--lcm-url",
                    (char *)url,
                    "--once",
                    "--bump-at",
                    (char *)bump_at,
                    (char *)S->option,
                    BUMP_ARG,
                    NULL};
    return sys_spawn(argv, log, NULL);
}

static void test_drift_restart(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700];
    sys_tmpdir(S->name, dir, sizeof dir);
    sys_url(S->port, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    sys_write_config(cfg, url, dir,
                     "[station]\nsettle_time = 0.6\n\n[solve]\nmethod = auto\nmin_pairs = 3\n\n"
                     "[drift]\nenabled = true\nalpha = 0.001\nconsecutive = 2\n");
    simcell_config truth;
    simcell_config_default(&truth);
    axyb_transform D, Di, base;
    bump_of(BUMP, &D);
    axyb_transform_inverse(&D, &Di);
    axyb_transform_compose(&Di, &truth.base_in_world, &base); /* BASE' = D^-1 BASE */
    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};

    /* The first run ends with the drift raised: the 2 stations after the bump fail. */
    sys_listener l;
    assert_int_equal(sys_listen(&l, url), 0);
    watch w;
    memset(&w, 0, sizeof w);
    axyb_daemon_status_t_subscription_t *ss =
        axyb_daemon_status_t_subscribe(l.lcm, "AXYB_STATUS", on_status, &w);
    axyb_calibration_t_subscription_t *cs =
        axyb_calibration_t_subscribe(l.lcm, "AXYB_CALIBRATION", on_cal, &w);
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(&l, 1.0, 0);
    char at[32];
    snprintf(at, sizeof at, "%g", PRE * (DWELL + MOVE) - MOVE / 2);
    pid_t sim = run_sim(url, S->seed, PRE + 2, at, logs);
    assert_true(sim > 0);
    double plan = (PRE + 2) * DWELL + (PRE + 1) * MOVE;
    sys_pump(&l, plan + 2.0, 0);
    int sim_rc = sys_wait(sim, 10.0);
    for (int i = 0; i < 50 && !w.drift_seen; i++)
        sys_pump(&l, 0.1, 0);
    axyb_daemon_status_t_unsubscribe(l.lcm, ss);
    axyb_calibration_t_unsubscribe(l.lcm, cs);
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);
    int pending = file_exists(dir, "drift.json"), cal = file_exists(dir, "calibration.json");
    printf("[%s] first run: drift seen %d (\"%s\"), alarms %d, recalibrations %d; drift.json %d, "
           "calibration.json %d; sim rc %d, axybd rc %d\n",
           S->name, w.drift_seen, w.drift_error, w.alarms, w.recal_received, pending, cal, sim_rc,
           daemon_rc);
    if (!w.drift_seen || w.recal_received)
        sys_dump(logd);
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_true(w.drift_seen);
    assert_int_equal(w.recal_received, 0); /* stopped before the re-calibration */
    assert_true(pending);
    assert_false(cal); /* archived with the pairs before the drift */

    /* The restart: in the drift again, before any input. */
    sys_listener l2;
    assert_int_equal(sys_listen(&l2, url), 0);
    watch w2;
    memset(&w2, 0, sizeof w2);
    ss = axyb_daemon_status_t_subscribe(l2.lcm, "AXYB_STATUS", on_status, &w2);
    cs = axyb_calibration_t_subscribe(l2.lcm, "AXYB_CALIBRATION", on_cal, &w2);
    daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    for (int i = 0; i < 50 && !w2.drift_seen; i++)
        sys_pump(&l2, 0.1, 0);
    printf("[%s] after the restart: drift seen %d (\"%s\"), %d calibrations\n", S->name,
           w2.drift_seen, w2.drift_error, l2.cal.received);
    if (!w2.drift_seen)
        sys_dump(logd);
    assert_true(w2.drift_seen);
    assert_non_null(strstr(w2.drift_error, S->side));
    assert_non_null(strstr(w2.drift_error, "raised before the restart"));
    assert_int_equal(l2.cal.received, 0);

    /* The moved cell again: 3 stations; with the 2 kept pairs, the re-calibration. */
    sim = run_sim(url, "24", 3, "0", logs);
    assert_true(sim > 0);
    sys_pump(&l2, 3 * DWELL + 2 * MOVE + 8.0, 5);
    sim_rc = sys_wait(sim, 10.0);
    sys_pump(&l2, 1.0, 0);
    axyb_daemon_status_t_unsubscribe(l2.lcm, ss);
    axyb_calibration_t_unsubscribe(l2.lcm, cs);
    sys_unlisten(&l2);
    daemon_rc = sys_stop(daemon, 10.0);
    double bp, br;
    sys_errors(&l2.cal.base, &base, &bp, &br);
    pending = file_exists(dir, "drift.json");
    printf("[%s] second run: %d calibrations, last %d pairs, recalibration %d \"%s\"; BASE vs the "
           "moved truth %.4f mm %.5f deg; drift.json %d; status %s; sim rc %d, axybd rc %d\n",
           S->name, l2.cal.received, l2.cal.num_pairs, w2.last_recal, w2.recal_text, bp, br,
           pending, l2.status.state, sim_rc, daemon_rc);
    if (!(l2.cal.received > 0 && w2.last_recal))
        sys_dump(logd);
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_true(l2.cal.received > 0);
    assert_true(w2.last_recal);
    assert_int_equal(w2.recal_received, l2.cal.received);
    assert_non_null(strstr(w2.recal_text, S->side));
    assert_int_equal(l2.cal.num_pairs, 5);
    assert_true(bp <= 0.1 && br <= 0.01);
    assert_string_equal(l2.status.state, "calibrated");
    assert_false(pending);
    char json_path[700];
    snprintf(json_path, sizeof json_path, "%s/calibration.json", dir);
    size_t len = 0;
    char *text = read_text(json_path, &len);
    assert_non_null(text);
    assert_non_null(strstr(text, "\"recalibration\": true"));
    assert_non_null(strstr(text, S->side));
    free(text);
}

int main(void)
{
    const struct CMUnitTest drift[] = {cmocka_unit_test(test_drift)};
    const struct CMUnitTest restart[] = {cmocka_unit_test(test_drift_restart)};
    if (DRIFT_SCENARIO == 2)
        return cmocka_run_group_tests(restart, NULL, NULL);
    return cmocka_run_group_tests(drift, NULL, NULL);
}
