/* System test: a failed kinematic solve's last_error clears once a later kinematic solve
 * succeeds. axybd and axyb-sim-cell share a 16-joint arm (an INI model written here): 16 x 4
 * geometry parameters + 12 of BASE and TOOL = 76, so from kinematics_min_pairs = 10 up to 12
 * pairs (at most 72 residuals) the kinematic solve fails ("too few samples") and the BASE/TOOL
 * solve is published with last_error saying why; from 13 pairs on it can succeed, and by the
 * end of the 16 stations it has: the status's last_error must then no longer name the failure
 * (it no longer holds), and axybd's log must say it cleared it. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "syshelp.h"

#define DEG      (M_PI / 180.0)
#define STATIONS 16
#define PORT     7771

typedef struct watch {
    int failed_seen;  /* a status's last_error named the failed kinematic solve */
    int failed_pairs; /* the pairs of the first such status */
    char failed_text[512];
    char last_error[512]; /* of the last status */
    int status_pairs;
    int kinematic; /* calibrations with the kinematic parameters */
    int last_kinematic, last_pairs;
    int cals;         /* calibrations received */
    int status_after; /* calibrations received before the last status */
} watch;

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    if (strstr(m->last_error, "kinematic calibration failed") != NULL && !w->failed_seen) {
        w->failed_seen = 1;
        w->failed_pairs = m->pairs;
        snprintf(w->failed_text, sizeof w->failed_text, "%s", m->last_error);
    }
    snprintf(w->last_error, sizeof w->last_error, "%s", m->last_error);
    w->status_pairs = m->pairs;
    w->status_after = w->cals;
}

static void on_cal(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                   void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    w->cals++;
    w->kinematic += m->num_kinematic > 0;
    w->last_kinematic = m->num_kinematic;
    w->last_pairs = m->num_pairs;
}

static char *read_text(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *t = malloc((size_t)n + 1);
    size_t got = fread(t, 1, (size_t)n, f);
    t[got] = '\0';
    fclose(f);
    return t;
}

static void test_kinematic_error_clears(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700], model[700];
    sys_tmpdir("kinematics_error", dir, sizeof dir);
    sys_url(PORT, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    snprintf(model, sizeof model, "%s/arm16.ini", dir);

    /* The arm: alternating +-90 deg twists (no two axes parallel), links of 20-40 mm offset
     * and 30-60 mm length; the same model for both (the geometry is not what is tested). */
    axyb_robot_model m;
    memset(&m, 0, sizeof m);
    snprintf(m.name, sizeof m.name, "arm16");
    m.convention = AXYB_DH_STANDARD;
    m.joints = 16;
    for (int j = 0; j < 16; j++) {
        m.link[j].type = AXYB_JOINT_REVOLUTE;
        m.link[j].d = 20 + j;
        m.link[j].a = 60 - 2 * j;
        m.link[j].alpha = (j % 2 ? -1 : 1) * 90 * DEG;
    }
    axyb_error e;
    char *ini = axyb_model_write_ini(&m, 1e-3, &e);
    assert_non_null(ini);
    FILE *f = fopen(model, "w");
    assert_non_null(f);
    fputs(ini, f);
    fclose(f);
    free(ini);

    f = fopen(cfg, "w");
    assert_non_null(f);
    fprintf(f,
            "[lcm]\nurl = %s\n\n[tracker]\nsource = lcm\n\n[joints]\nsource = lcm\n\n"
            "[robot]\nmodel_file = %s\n\n[state]\ndirectory = %s\n\n"
            "[station]\nsettle_time = 0.15\n\n[solve]\nmethod = auto\nmin_pairs = 3\n"
            "kinematics = true\nkinematics_min_pairs = 10\n\n[drift]\nenabled = false\n",
            url, model, dir);
    fclose(f);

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

    char stations[16];
    snprintf(stations, sizeof stations, "%d", STATIONS);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "31",
                        "--model",
                        model,
                        "--stations",
                        stations,
                        "--dwell",
                        "0.5",
                        "--move",
                        "0.25",
                        "--lcm-url",
                        url,
                        "--once",
                        "--quiet",
                        NULL};
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);
    double plan = STATIONS * 0.75;
    int sim_rc = -2;
    /* Until the simulator is done, then until a status has come after the last pair's solve. */
    for (double t = 0; t < plan + 20 && sim_rc == -2; t += 0.5) {
        sys_pump(&l, 0.5, 0);
        sim_rc = sys_wait(sim, 0);
    }
    if (sim_rc == -2)
        sim_rc = sys_stop(sim, 5.0);
    /* The last pairs' solves may still be running, one after the other (each a 76-parameter
     * kinematic solve with its cross-validation: 4-7 s in the sanitizer build, and axybd sends
     * no status meanwhile): listen until axybd is idle - a status after the last calibration,
     * counting the pairs that calibration used (every pair: the drift watch is off). */
    for (double t = 0;
         t < 90.0 && !(w.cals > 0 && w.status_after == w.cals && w.status_pairs == w.last_pairs);
         t += 0.1)
        sys_pump(&l, 0.1, 0);
    axyb_daemon_status_t_unsubscribe(l.lcm, ss);
    axyb_calibration_t_unsubscribe(l.lcm, cs);
    sys_unlisten(&l);
    int daemon_rc = sys_stop(daemon, 10.0);

    char *log = read_text(logd);
    int cleared = log != NULL && strstr(log, "kinematic calibration solved: cleared") != NULL;
    printf("kinematic failure seen %d at %d pairs: \"%.200s\"; %d kinematic calibrations, the "
           "last %d parameters from %d pairs; last_error at the end \"%s\" (%d pairs); cleared "
           "logged %d; sim rc %d, axybd rc %d\n",
           w.failed_seen, w.failed_pairs, w.failed_text, w.kinematic, w.last_kinematic,
           w.last_pairs, w.last_error, w.status_pairs, cleared, sim_rc, daemon_rc);
    if (!(w.failed_seen && w.last_kinematic > 0 && strstr(w.last_error, "kinematic") == NULL &&
          cleared)) {
        sys_dump(logd);
        sys_dump(logs);
    }
    free(log);
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    /* The failure was reported while it held ... */
    assert_true(w.failed_seen);
    assert_true(w.failed_pairs >= 10);
    assert_non_null(strstr(w.failed_text, "too few samples"));
    /* ... and is gone once the kinematic solve works. */
    assert_true(w.kinematic > 0);
    assert_true(w.last_kinematic > 0);
    assert_null(strstr(w.last_error, "kinematic calibration failed"));
    assert_true(cleared);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_kinematic_error_clears)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
