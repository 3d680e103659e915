/* System test of axybd's live guidance (issue 12): axybd and axyb-sim-cell as separate processes
 * over real LCM (udpm on loopback, ttl=0). axybd runs the simulator's PUMA 560 from a model file
 * that adds joint limits (so the candidate pool is sampled within them) and a target_std_pos.
 * The test decodes every AXYB_GUIDANCE message with the generated C type and checks that
 *  - one comes after each pair (pairs 1, 2, ... and after each solve's calibration),
 *  - the predicted tool-point std falls as pairs come in,
 *  - every suggested next configuration is within the model's limits,
 *  - status says "collecting" (with "need ~K more stations") while the published predicted
 *    maximum is above the target, and "calibrated" only once it is at or below it;
 * and, as an independent truth, that the predicted std is of the size of the calibration's actual
 * tool-point error against the simulator's truth. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "axyb/axyb.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "axyb_guidance_t.h"
#include "simcell.h"
#include "syshelp.h"

#define PORT     7761
#define STATIONS 9
#define MAX_EV   4096
#define DEG      (M_PI / 180.0)

#define assert_near(a, b, eps)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b), e_ = (eps);                                                     \
        if (!(fabs(a_ - b_) <= e_))                                                                \
            fail_msg("%s = %.17g, expected %.17g within %g", #a, a_, b_, e_);                      \
    } while (0)

/* Generous limits around the simulator's plan ranges (simcell.c's plan_lo/plan_hi), degrees. */
static const double lim_lo[6] = {-160, -200, -60, -170, -120, -200};
static const double lim_hi[6] = {160, 20, 200, 170, 120, 200};

typedef struct event {
    char kind; /* 'g' guidance, 's' status, 'c' calibration */
    int pairs;
    double std_max, std_rms, target, next_max;
    int target_met, needed, num_joints, next_ok;
    char state[32];
    char text[256];
} event;

typedef struct timeline {
    event ev[MAX_EV];
    int n;
} timeline;

static event *push(timeline *t, char kind)
{
    if (t->n >= MAX_EV)
        return NULL;
    event *e = &t->ev[t->n++];
    memset(e, 0, sizeof *e);
    e->kind = kind;
    return e;
}

static void on_guidance(const lcm_recv_buf_t *rb, const char *ch, const axyb_guidance_t *m,
                        void *user)
{
    (void)rb;
    (void)ch;
    event *e = push(user, 'g');
    if (e == NULL)
        return;
    e->pairs = m->pairs;
    e->std_max = m->predicted_std_max;
    e->std_rms = m->predicted_std_rms;
    e->target = m->target_std_pos;
    e->target_met = m->target_met;
    e->needed = m->stations_needed;
    e->num_joints = m->num_joints;
    e->next_max = m->next_expected_std_max;
    e->next_ok = 1;
    for (int j = 0; j < m->num_joints; j++) {
        double v = m->next_joints[j];
        if (j >= 6 || !(v >= lim_lo[j] * DEG - 1e-9 && v <= lim_hi[j] * DEG + 1e-9))
            e->next_ok = 0;
    }
    snprintf(e->text, sizeof e->text, "%s", m->text);
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    event *e = push(user, 's');
    if (e == NULL)
        return;
    e->pairs = m->pairs;
    e->std_max = m->predicted_std_max;
    e->target = m->target_std_pos;
    e->needed = m->stations_needed;
    snprintf(e->state, sizeof e->state, "%s", m->state);
    snprintf(e->text, sizeof e->text, "%s", m->last_error);
}

static void on_calibration(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                           void *user)
{
    (void)rb;
    (void)ch;
    event *e = push(user, 'c');
    if (e != NULL)
        e->pairs = m->num_pairs;
}

/* puma560 as the simulator has it (axyb_model_builtin), written as an INI model with limits. */
static void write_model(const char *path)
{
    axyb_robot_model m;
    axyb_error err;
    assert_int_equal(axyb_model_builtin("puma560", &m, &err), AXYB_OK);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "[robot]\nname = puma560-limits\nconvention = standard\njoints = %d\n", m.joints);
    for (int j = 0; j < m.joints; j++)
        fprintf(f,
                "\n[joint%d]\ntype = revolute\ntheta_rad = %.17g\nd = %.17g\na = %.17g\n"
                "alpha_rad = %.17g\nmin_deg = %g\nmax_deg = %g\n",
                j + 1, m.link[j].theta, m.link[j].d, m.link[j].a, m.link[j].alpha, lim_lo[j],
                lim_hi[j]);
    fclose(f);
}

static void run_cell(const char *dir, const char *extra, timeline *t, sys_listener *l)
{
    char url[128], cfg[700], logd[700], logs[700];
    sys_url(PORT, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    /* sys_write_config names the built-in model; this test needs model_file instead. */
    FILE *f = fopen(cfg, "w");
    assert_non_null(f);
    fprintf(f,
            "[lcm]\nurl = %s\n\n[tracker]\nsource = lcm\n\n[joints]\nsource = lcm\n\n"
            "[state]\ndirectory = %s\n\n%s",
            url, dir, extra);
    fclose(f);
    assert_int_equal(sys_listen(l, url), 0);
    axyb_guidance_t_subscription_t *sg =
        axyb_guidance_t_subscribe(l->lcm, "AXYB_GUIDANCE", on_guidance, t);
    axyb_daemon_status_t_subscription_t *ss =
        axyb_daemon_status_t_subscribe(l->lcm, "AXYB_STATUS", on_status, t);
    axyb_calibration_t_subscription_t *sc =
        axyb_calibration_t_subscribe(l->lcm, "AXYB_CALIBRATION", on_calibration, t);

    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    sys_pump(l, 1.0, 0);
    char stations[16];
    snprintf(stations, sizeof stations, "%d", STATIONS);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "31",
                        "--stations",
                        stations,
                        "--dwell",
                        "1.5",
                        "--move",
                        "1.0",
                        "--lcm-url",
                        url,
                        "--once",
                        NULL};
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);
    sys_pump(l, STATIONS * 2.5 + 10.0, STATIONS);
    int sim_rc = sys_wait(sim, 10.0);
    sys_pump(l, 2.5, 0); /* the last status messages */
    axyb_guidance_t_unsubscribe(l->lcm, sg);
    axyb_daemon_status_t_unsubscribe(l->lcm, ss);
    axyb_calibration_t_unsubscribe(l->lcm, sc);
    int daemon_rc = sys_stop(daemon, 10.0);
    if (sim_rc != 0 || daemon_rc != 0 || l->cal.num_pairs != STATIONS) {
        sys_dump(logd);
        sys_dump(logs);
    }
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_int_equal(l->cal.num_pairs, STATIONS);
}

static timeline tl; /* large: static storage */

static void test_guidance(void **state)
{
    (void)state;
    char dir[600], model[700];
    sys_tmpdir("guidance", dir, sizeof dir);
    snprintf(model, sizeof model, "%s/puma-limits.ini", dir);
    write_model(model);
    /* The noise is given (what a pair's averaging makes of the cell's Table II level 1: about
     * 0.1 / sqrt(3) mm and 0.01 / sqrt(3) deg per sample over ~120 samples), so the information
     * only grows and the predicted std must fall at every pair (with the noise estimated it may
     * rise when a pair raises the estimate; the unit test and bench/guidance cover that case).
     * The target sits between the predicted error of the first solves and that of all
     * STATIONS pairs (figures printed below; a target the run never reaches, or one met at the
     * first solve, would test nothing and fails the checks that follow). */
    const double target = 0.0115;
    char extra[1200];
    snprintf(extra, sizeof extra,
             "[robot]\nmodel_file = %s\n\n[station]\nsettle_time = 0.6\n\n[solve]\nmethod = "
             "auto\nsigma_pos = 0.006\nsigma_rot_deg = 0.0006\n\n[guidance]\nsamples = "
             "400\nworkspace_samples = 100\ntarget_std_pos = %g\n",
             model, target);
    sys_listener l;
    run_cell(dir, extra, &tl, &l);

    /* Every pair gives a guidance message: pairs 1 and 2 before any solve, then one after each
     * calibration with that calibration's pair count. */
    int seen[STATIONS + 1] = {0};
    int first_pred = -1, last_pred = -1, increases = 0, suggestions = 0;
    double prev = 0;
    for (int i = 0; i < tl.n; i++) {
        const event *e = &tl.ev[i];
        if (e->kind != 'g')
            continue;
        if (e->pairs >= 0 && e->pairs <= STATIONS)
            seen[e->pairs]++;
        printf("guidance: %d pairs, std %.5f max %.5f rms, needed %d, met %d, next %.5f: %s\n",
               e->pairs, e->std_max, e->std_rms, e->needed, e->target_met, e->next_max, e->text);
        assert_near(e->target, target, 1e-12);
        if (e->num_joints > 0) {
            suggestions++;
            assert_int_equal(e->num_joints, 6);
            assert_true(e->next_ok); /* within the model's limits */
        }
        if (e->std_max > 0) {
            assert_true(e->std_rms > 0 && e->std_rms <= e->std_max);
            assert_int_equal(e->target_met, e->std_max <= target);
            assert_int_equal(e->needed == 0, e->target_met);
            if (e->num_joints > 0)
                assert_true(e->next_max > 0 && e->next_max <= e->std_max * 1.0000001);
            if (first_pred < 0)
                first_pred = i;
            else if (e->std_max > prev * 1.01) /* 1 %: the linearisation point moves */
                increases++;
            prev = e->std_max;
            last_pred = i;
        } else {
            assert_false(e->target_met);
            assert_non_null(strstr(e->text, "need"));
        }
    }
    for (int k = 1; k <= STATIONS; k++) {
        if (seen[k] == 0)
            printf("no guidance message for %d pairs\n", k);
        assert_true(seen[k] > 0);
    }
    /* After each calibration a guidance message with the same pair count follows. */
    for (int i = 0; i < tl.n; i++) {
        if (tl.ev[i].kind != 'c')
            continue;
        int found = 0;
        for (int j = i + 1; j < tl.n && !found; j++)
            found = tl.ev[j].kind == 'g' && tl.ev[j].pairs == tl.ev[i].pairs;
        assert_true(found);
    }
    assert_true(suggestions >= STATIONS);
    assert_true(first_pred >= 0);
    const event *f = &tl.ev[first_pred], *z = &tl.ev[last_pred];
    printf("predicted std max: %.5f at %d pairs -> %.5f at %d pairs (%d increases); target %g\n",
           f->std_max, f->pairs, z->std_max, z->pairs, increases, target);
    assert_true(z->pairs == STATIONS);
    assert_true(z->std_max < 0.7 * f->std_max); /* falls as pairs come in */
    assert_int_equal(increases, 0);             /* the noise is given: information only grows */
    /* The target is crossed during the run, not before the first solve nor never. */
    assert_true(f->std_max > target);
    assert_true(z->std_max <= target);

    /* Status: "calibrated" only with a published predicted maximum at or below the target;
     * "collecting" with a calibration but the target unmet, saying how many more. */
    int calibrated = 0, collecting_solved = 0;
    for (int i = 0; i < tl.n; i++) {
        const event *e = &tl.ev[i];
        if (e->kind != 's')
            continue;
        assert_near(e->target, target, 1e-12);
        if (strcmp(e->state, "calibrated") == 0) {
            calibrated++;
            assert_true(e->std_max > 0 && e->std_max <= target);
            assert_int_equal(e->needed, 0);
        } else if (e->std_max > target) {
            assert_string_not_equal(e->state, "calibrated");
            if (strcmp(e->state, "collecting") == 0) {
                collecting_solved++;
                assert_true(e->needed >= 1);
                assert_non_null(strstr(e->text, "more station"));
            }
        }
    }
    printf("status: %d calibrated, %d collecting with an unmet target\n", calibrated,
           collecting_solved);
    assert_true(calibrated > 0);
    assert_true(collecting_solved > 0);
    /* The last status is calibrated. */
    for (int i = tl.n - 1; i >= 0; i--) {
        if (tl.ev[i].kind == 's') {
            assert_string_equal(tl.ev[i].state, "calibrated");
            break;
        }
    }

    /* Independent truth: the actual error of the calibrated tool point over the limits'
     * workspace, against the simulator's truth, is of the predicted size (one run: within a
     * factor of 5 either way; bench/guidance measures the ratio over many). */
    simcell_config truth;
    simcell_config_default(&truth);
    axyb_robot_model m;
    axyb_error err;
    assert_int_equal(axyb_model_builtin("puma560", &m, &err), AXYB_OK);
    double sum = 0;
    uint64_t s = 12345;
    const int nw = 200;
    for (int k = 0; k < nw; k++) {
        double q[6];
        for (int j = 0; j < 6; j++) {
            s = s * 6364136223846793005ULL + 1442695040888963407ULL;
            double u = (double)(s >> 11) / 9007199254740992.0;
            q[j] = (lim_lo[j] + (lim_hi[j] - lim_lo[j]) * u) * DEG;
        }
        axyb_transform B, a_est, a_true, t1;
        assert_int_equal(axyb_fk(&m, q, 6, &B, &err), AXYB_OK);
        axyb_transform_compose(&l.cal.base, &B, &t1);
        axyb_transform_compose(&t1, &l.cal.tool, &a_est);
        axyb_transform_compose(&truth.base_in_world, &B, &t1);
        axyb_transform_compose(&t1, &truth.tool_in_flange, &a_true);
        double d2 = 0;
        for (int i = 0; i < 3; i++)
            d2 += (a_est.t[i] - a_true.t[i]) * (a_est.t[i] - a_true.t[i]);
        sum += d2;
    }
    double actual = sqrt(sum / nw);
    printf("actual tool-point error RMS %.5f, predicted RMS %.5f (ratio %.2f)\n", actual,
           z->std_rms, z->std_rms / actual);
    assert_true(z->std_rms < 5 * actual && actual < 5 * z->std_rms);
    sys_unlisten(&l);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_guidance)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
