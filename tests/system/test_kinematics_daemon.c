/* System test (issue 14): axybd's kinematic calibration. axyb-sim-cell runs a PUMA 560 whose
 * geometry is off the nominal model by Model-3-sized errors (theta, alpha +-0.05 deg, d, a
 * +-0.5 mm per joint, plus a 0.05 deg tilt of the parallel axes 2-3), given to it as an INI model
 * (--model); axybd has the nominal puma560 and [solve] kinematics = true. Checked against the
 * simulator's truth (its model and BASE/TOOL), not against the daemon's own output:
 *  - below kinematics_min_pairs every calibration is BASE/TOOL only (num_kinematic = 0), from it
 *    on it carries the parameters;
 *  - the identified parameters equal the truth perturbation within 4 std;
 *  - the published BASE/TOOL are closer to the truth than a BASE/TOOL-only solve of the same
 *    pairs (computed here from pairs.json with axyb_solve on the nominal model);
 *  - model.ini parses and, with the published BASE/TOOL, predicts the true robot's tool to
 *    < 0.1 mm at configurations the calibration never saw.
 * Scenario 1: kinematics = false keeps the BASE/TOOL-only path (same perturbed cell).
 * Scenario 2: a URDF robot (tests/models/ur5e_like.urdf, base_link..tool0; the sim on a copy
 * whose joint origins are moved by up to 0.3 mm / 0.05 deg, test_urdf_perturb.h): model.urdf is
 * written instead of model.ini, parses, and predicts the tool likewise, better than the nominal
 * URDF with a BASE/TOOL-only solve.
 *
 * KIN_SCENARIO (set by CMake) picks the scenario; each has its own port. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include <cmocka.h>

#include "axyb/formats.h"
#include "axyb_calibration_t.h"
#include "simcell.h"
#include "store.h"
#include "syshelp.h"
#include "test_urdf_perturb.h"

#define DEG           (M_PI / 180.0)
#define KIN_MIN_PAIRS 40

typedef struct scenario {
    const char *name;
    int port;
    int kinematics;
    int stations;
    const char *dwell, *move;
    int min_pairs_expected; /* pairs the run must reach */
    int urdf;               /* the robot is tests/models/ur5e_like.urdf (base_link..tool0) */
} scenario;

static const scenario scenarios[] = {
    /* 48 stations of 0.5 s + 0.25 s: ~36 s of plan, >= 40 pairs even with a few rejected. */
    {"kinematics", 7761, 1, 48, "0.5", "0.25", KIN_MIN_PAIRS + 1, 0},
    {"kinematics_off", 7762, 0, 12, "0.6", "0.3", 10, 0},
    {"kinematics_urdf", 7763, 1, 48, "0.5", "0.25", KIN_MIN_PAIRS + 1, 1},
};
#define URDF_PATH AXYB_SOURCE_DIR "/tests/models/ur5e_like.urdf"
static const scenario *S = &scenarios[KIN_SCENARIO];

/* ---- what axybd published ------------------------------------------------------------ */

typedef struct kin_param {
    int joint;
    char name[20];
    double nominal, estimate, std;
    int identified;
} kin_param;

typedef struct listener {
    int received;
    int status, num_pairs;
    axyb_transform tool, base;
    double tool_std_pos[3], base_std_pos[3];
    int num_kinematic;
    kin_param param[128];
    double cv_position, cv_rotation;
    char diagnostics[512];
    /* Every calibration: kinematic exactly when it had >= KIN_MIN_PAIRS pairs (with kinematics
     * on). The count of those that broke it, and the first such. */
    int wrong_kind;
    char wrong_what[160];
    int kinematic_seen;
} listener;

static void pose_to(const axyb_pose_t *p, axyb_transform *out)
{
    const axyb_quat q = {p->orientation[0], p->orientation[1], p->orientation[2],
                         p->orientation[3]};
    axyb_error e;
    assert_int_equal(axyb_transform_from_quat(&q, p->position, 1e-6, out, &e), AXYB_OK);
}

static void on_calibration(const lcm_recv_buf_t *rbuf, const char *channel,
                           const axyb_calibration_t *m, void *user)
{
    (void)rbuf;
    (void)channel;
    listener *l = user;
    l->received++;
    l->status = m->status;
    l->num_pairs = m->num_pairs;
    pose_to(&m->tool_in_flange, &l->tool);
    pose_to(&m->base_in_world, &l->base);
    memcpy(l->tool_std_pos, m->tool_std_translation, sizeof l->tool_std_pos);
    memcpy(l->base_std_pos, m->base_std_translation, sizeof l->base_std_pos);
    snprintf(l->diagnostics, sizeof l->diagnostics, "%s", m->diagnostics);
    int n = m->num_kinematic < 128 ? m->num_kinematic : 128;
    l->num_kinematic = m->num_kinematic;
    for (int i = 0; i < n; i++) {
        kin_param *p = &l->param[i];
        p->joint = m->kinematic_joint[i];
        snprintf(p->name, sizeof p->name, "%s", m->kinematic_name[i]);
        p->nominal = m->kinematic_nominal[i];
        p->estimate = m->kinematic_estimate[i];
        p->std = m->kinematic_std[i];
        p->identified = m->kinematic_identified[i];
    }
    l->cv_position = m->kinematic_cv_position;
    l->cv_rotation = m->kinematic_cv_rotation;
    int want = S->kinematics && m->status == 0 && m->num_pairs >= KIN_MIN_PAIRS;
    if ((m->num_kinematic > 0) != want) {
        if (l->wrong_kind++ == 0)
            snprintf(l->wrong_what, sizeof l->wrong_what,
                     "%d pairs: num_kinematic %d (kinematics %s)", m->num_pairs, m->num_kinematic,
                     S->kinematics ? "on" : "off");
    }
    if (m->num_kinematic > 0)
        l->kinematic_seen++;
}

/* ---- the truth ----------------------------------------------------------------------- */

/* The true robot: the nominal PUMA 560 with a fixed Model-3-sized error on every joint (signs
 * alternate so that no two joints' errors are alike) and Hayati's beta2 = 0.05 deg. */
static void true_model(const axyb_robot_model *nominal, axyb_robot_model *out)
{
    *out = *nominal;
    for (int j = 0; j < nominal->joints; j++) {
        const double s1 = (j % 2) ? -1.0 : 1.0, s2 = (j % 3) ? 1.0 : -1.0;
        out->link[j].theta += s1 * 0.05 * DEG;
        out->link[j].alpha += s2 * 0.05 * DEG;
        out->link[j].d += s2 * 0.5;
        out->link[j].a += -s1 * 0.5;
    }
    out->link[1].beta = 0.05 * DEG;
}

static double delta_of(const axyb_robot_model *nom, const axyb_robot_model *tru, int joint,
                       const char *name)
{
    const axyb_dh_link *a = &nom->link[joint - 1], *b = &tru->link[joint - 1];
    if (strcmp(name, "theta") == 0)
        return b->theta - a->theta;
    if (strcmp(name, "d") == 0)
        return b->d - a->d;
    if (strcmp(name, "a") == 0)
        return b->a - a->a;
    if (strcmp(name, "alpha") == 0)
        return b->alpha - a->alpha;
    if (strcmp(name, "beta") == 0)
        return b->beta - a->beta;
    fail_msg("unknown parameter %s", name);
    return 0;
}

/* One standard-DH link transform Rz(theta) Tz(d) Tx(a) Rx(alpha), typed here again (a second
 * implementation, not libaxyb's). */
static void dh_link(double theta, double d, double a, double alpha, axyb_transform *out)
{
    const double ct = cos(theta), st = sin(theta), ca = cos(alpha), sa = sin(alpha);
    const double R[9] = {ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0, sa, ca};
    memcpy(out->R, R, sizeof R);
    out->t[0] = a * ct;
    out->t[1] = a * st;
    out->t[2] = d;
}

/* The BASE and TOOL a kinematic calibration can find at best: the errors of theta1 and d1 are
 * motions of the base (Rz, Tz commute with joint 1's rotation) and joint 6's are a constant
 * flange offset, so standard DH leaves them to BASE and TOOL ("absorbed by"):
 *   BASE' = BASE Rz(dtheta1) Tz(dd1),  TOOL' = [Tz(d6) Tx(a6) Rx(alpha6)]^-1 true_link6(0) TOOL. */
static void effective_truth(const axyb_robot_model *nom, const axyb_robot_model *tru,
                            const simcell_config *cell, axyb_transform *base, axyb_transform *tool)
{
    axyb_transform b1;
    dh_link(tru->link[0].theta - nom->link[0].theta, tru->link[0].d - nom->link[0].d, 0, 0, &b1);
    axyb_transform_compose(&cell->base_in_world, &b1, base);
    const int n = nom->joints - 1;
    const axyb_dh_link *ln = &nom->link[n], *lt = &tru->link[n];
    axyb_transform cn, ct, cni, c;
    dh_link(0, ln->d, ln->a, ln->alpha, &cn);
    dh_link(lt->theta - ln->theta, lt->d, lt->a, lt->alpha, &ct);
    axyb_transform_inverse(&cn, &cni);
    axyb_transform_compose(&cni, &ct, &c);
    axyb_transform_compose(&c, &cell->tool_in_flange, tool);
}

/* The tool pose BASE FK(q) TOOL. */
static void tool_pose(const axyb_robot_model *m, const axyb_transform *base,
                      const axyb_transform *tool, const double *q, axyb_transform *out)
{
    axyb_transform B, t;
    axyb_error e;
    assert_int_equal(axyb_fk(m, q, (size_t)m->joints, &B, &e), AXYB_OK);
    axyb_transform_compose(base, &B, &t);
    axyb_transform_compose(&t, tool, out);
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

/* The BASE/TOOL-only solve of the pairs axybd stored (pairs.json), B_i = FK_nominal(q_i): what
 * the daemon would publish without the kinematic calibration. */
static int bt_only(const char *dir, const axyb_robot_model *nom, axyb_transform *tool,
                   axyb_transform *base)
{
    store *s = store_create(dir, 100000);
    assert_non_null(s);
    char msg[512];
    assert_int_equal(store_load(s, msg, sizeof msg), 0);
    int m = store_count(s);
    axyb_pair *pairs = calloc((size_t)m, sizeof *pairs);
    int used = 0;
    axyb_error e;
    for (int i = 0; i < m; i++) {
        const station_pair *sp = store_get(s, i);
        if (sp->excluded)
            continue;
        const axyb_quat q = {sp->orientation[0], sp->orientation[1], sp->orientation[2],
                             sp->orientation[3]};
        assert_int_equal(
            axyb_transform_from_quat(&q, sp->position, AXYB_QUAT_TOL, &pairs[used].A, &e), AXYB_OK);
        assert_int_equal(axyb_fk(nom, sp->q, (size_t)sp->num_joints, &pairs[used].B, &e), AXYB_OK);
        used++;
    }
    axyb_options o;
    axyb_options_default(&o);
    axyb_result r;
    assert_int_equal(axyb_solve(pairs, (size_t)used, &o, &r, NULL, &e), AXYB_OK);
    axyb_transform_inverse(&r.X, tool);
    *base = r.Y;
    free(pairs);
    store_destroy(s);
    return used;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec / 1e9;
}

static void test_daemon_kinematics(void **state)
{
    (void)state;
    char dir[600], url[128], cfg[700], logd[700], logs[700], model_path[700];
    sys_tmpdir(S->name, dir, sizeof dir);
    sys_url(S->port, url, sizeof url);
    snprintf(cfg, sizeof cfg, "%s/axybd.conf", dir);
    snprintf(logd, sizeof logd, "%s/axybd.log", dir);
    snprintf(logs, sizeof logs, "%s/sim.log", dir);
    snprintf(model_path, sizeof model_path, "%s/true-robot.ini", dir);

    /* The sim's robot, written as an INI model (the formats library writes it exactly); for the
     * URDF scenario the URDF itself. */
    axyb_robot_model nom, tru;
    axyb_error e;
    axyb_model_options mo;
    axyb_model_options_default(&mo);
    size_t len = 0;
    if (S->urdf) {
        mo.base_link = "base_link";
        mo.tip_link = "tool0";
        char *u = read_text(URDF_PATH, &len);
        assert_non_null(u);
        assert_int_equal(axyb_model_load(URDF_PATH, u, len, &mo, &nom, &e), AXYB_OK);
        /* The sim's robot: a copy of the URDF with its joint origins off (axybd has the source). */
        char *pert = urdf_perturb(u, ur5e_like_shifts, UR5E_LIKE_SHIFTS);
        free(u);
        assert_non_null(pert);
        snprintf(model_path, sizeof model_path, "%s/true-robot.urdf", dir);
        FILE *f = fopen(model_path, "w");
        assert_non_null(f);
        fputs(pert, f);
        fclose(f);
        assert_int_equal(axyb_model_load(model_path, pert, strlen(pert), &mo, &tru, &e), AXYB_OK);
        free(pert);
    } else {
        assert_int_equal(axyb_model_builtin("puma560", &nom, &e), AXYB_OK);
        assert_int_equal(nom.convention, AXYB_DH_STANDARD);
        true_model(&nom, &tru);
        char *ini = axyb_model_write_ini(&tru, 1e-3, &e);
        assert_non_null(ini);
        FILE *f = fopen(model_path, "w");
        assert_non_null(f);
        fputs(ini, f);
        fclose(f);
        free(ini);
    }

    /* Dwell 0.5 s, settle 0.15 s: ~70 tracker samples per window (min_samples 20). */
    char extra[512];
    snprintf(extra, sizeof extra,
             "[station]\nsettle_time = 0.15\n\n[solve]\nmethod = auto\nmin_pairs = 3\n"
             "kinematics = %s\nkinematics_min_pairs = %d\n",
             S->kinematics ? "true" : "false", S->kinematics ? KIN_MIN_PAIRS : 10);
    if (S->urdf) {
        /* sys_write_config's [robot] is the built-in puma560: this one names the URDF. */
        FILE *cf = fopen(cfg, "w");
        assert_non_null(cf);
        fprintf(cf,
                "[lcm]\nurl = %s\n\n[tracker]\nsource = lcm\n\n[joints]\nsource = lcm\n\n"
                "[robot]\nmodel_file = %s\nbase_link = base_link\ntip_link = tool0\n\n"
                "[state]\ndirectory = %s\n\n%s",
                url, URDF_PATH, dir, extra);
        fclose(cf);
    } else {
        sys_write_config(cfg, url, dir, extra);
    }

    lcm_t *lcm = lcm_create(url);
    assert_non_null(lcm);
    listener l;
    memset(&l, 0, sizeof l);
    axyb_calibration_t_subscription_t *sub =
        axyb_calibration_t_subscribe(lcm, "AXYB_CALIBRATION", on_calibration, &l);

    char *daemon_argv[] = {AXYB_BINARY_DIR "/daemon/axybd", "--config", cfg, NULL};
    pid_t daemon = sys_spawn(daemon_argv, logd, NULL);
    assert_true(daemon > 0);
    double t0 = now_s();
    while (now_s() - t0 < 1.0)
        lcm_handle_timeout(lcm, 100);

    char stations[16];
    snprintf(stations, sizeof stations, "%d", S->stations);
    char *sim_argv[] = {AXYB_BINARY_DIR "/tools/sim/axyb-sim-cell",
                        "--seed",
                        "21",
                        "--stations",
                        stations,
                        "--dwell",
                        (char *)S->dwell,
                        "--move",
                        (char *)S->move,
                        "--model",
                        model_path,
                        "--lcm-url",
                        url,
                        "--once",
                        S->urdf ? "--base-link" : NULL,
                        "base_link",
                        "--tip-link",
                        "tool0",
                        NULL};
    pid_t sim = sys_spawn(sim_argv, logs, NULL);
    assert_true(sim > 0);
    double plan = S->stations * (atof(S->dwell) + atof(S->move));
    t0 = now_s();
    int sim_rc = -2;
    while (now_s() - t0 < plan + 15.0) {
        lcm_handle_timeout(lcm, 100);
        if (sim_rc == -2)
            sim_rc = sys_wait(sim, 0);
        /* The plan is done and the last pair's calibration has come (or will not). */
        if (sim_rc != -2 && l.num_pairs >= S->min_pairs_expected)
            break;
        if (sim_rc != -2 && now_s() - t0 > plan + 5.0)
            break;
    }
    if (sim_rc == -2)
        sim_rc = sys_stop(sim, 5.0);
    /* The last pair's solve may still be running (a kinematic solve with its cross-validation
     * takes a second or more in the sanitizer build): listen until the calibrations have been
     * quiet for 2 s, so the last one heard is the one calibration.json holds. */
    t0 = now_s();
    double quiet_since = t0;
    int heard = l.received;
    while (now_s() - quiet_since < 2.0 && now_s() - t0 < 30.0) {
        lcm_handle_timeout(lcm, 100);
        if (l.received != heard) {
            heard = l.received;
            quiet_since = now_s();
        }
    }
    /* A solve queued at the stop still ends (and is published, and saved) before axybd exits. */
    int daemon_rc = sys_stop_listening(lcm, daemon, 30.0);
    axyb_calibration_t_unsubscribe(lcm, sub);
    lcm_destroy(lcm);

    printf("[%s] %d calibrations (%d kinematic), last: %d pairs, status %d, num_kinematic %d; "
           "sim rc %d, axybd rc %d\n  diagnostics: %s\n",
           S->name, l.received, l.kinematic_seen, l.num_pairs, l.status, l.num_kinematic, sim_rc,
           daemon_rc, l.diagnostics);
    int ok = sim_rc == 0 && daemon_rc == 0 && l.status == 0 &&
             l.num_pairs >= S->min_pairs_expected && l.wrong_kind == 0;
    if (!ok) {
        sys_dump(logd);
        sys_dump(logs);
    }
    assert_int_equal(sim_rc, 0);
    assert_int_equal(daemon_rc, 0);
    assert_int_equal(l.status, 0);
    assert_true(l.num_pairs >= S->min_pairs_expected);
    if (l.wrong_kind)
        fail_msg("%d calibrations of the wrong kind; first: %s", l.wrong_kind, l.wrong_what);

    char path[800];
    struct stat sb;
    snprintf(path, sizeof path, "%s/calibration.json", dir);
    char *json = read_text(path, &len);
    assert_non_null(json);
    axyb_transform ftool, fbase;
    assert_int_equal(axyb_calibration_parse(json, len, &ftool, &fbase, &e), AXYB_OK);
    double d[4];
    sys_errors(&ftool, &l.tool, &d[0], &d[1]);
    sys_errors(&fbase, &l.base, &d[2], &d[3]);
    const int has_block = strstr(json, "\"kinematics\"") != NULL;
    free(json); /* before the assertions: a failed one then leaks nothing */
    assert_true(d[0] < 1e-4 && d[2] < 1e-4 && d[1] < 1e-5 && d[3] < 1e-5);
    snprintf(path, sizeof path, "%s/model.ini", dir);

    axyb_transform bt_tool, bt_base;
    int used = bt_only(dir, &nom, &bt_tool, &bt_base);
    if (!S->kinematics) {
        /* The BASE/TOOL-only path: nothing kinematic published or written, the poses those of
         * axyb_solve on the nominal model. */
        assert_int_equal(l.num_kinematic, 0);
        assert_false(has_block);
        assert_int_not_equal(stat(path, &sb), 0);
        sys_errors(&bt_tool, &l.tool, &d[0], &d[1]);
        sys_errors(&bt_base, &l.base, &d[2], &d[3]);
        printf("[%s] %d pairs: published vs axyb_solve here: TOOL %.2g mm, BASE %.2g mm\n", S->name,
               used, d[0], d[2]);
        assert_true(d[0] < 1e-6 && d[2] < 1e-6 && d[1] < 1e-6 && d[3] < 1e-6);
        return;
    }

    assert_true(has_block);
    assert_true(l.num_kinematic > 0);
    simcell_config cell;
    simcell_config_default(&cell);
    axyb_transform bt_eval_base = bt_base, bt_eval_tool = bt_tool;
    if (S->urdf) {
        /* A general chain has no INI form: model.urdf, the source with calibrated origins. */
        assert_int_not_equal(stat(path, &sb), 0);
        snprintf(path, sizeof path, "%s/model.urdf", dir);
        goto predict;
    }
    /* The identified parameters against the truth perturbation. PUMA 560, standard DH: 30 of
     * 37 identifiable - theta1, d1 absorbed by BASE, joint 6's four by TOOL, and of d2, d3
     * (offsets along the parallel axes 1, 2) only the sum is determined. */
    int fixed = 0, identified = 0, joint_identified = 0;
    double d23 = delta_of(&nom, &tru, 2, "d") + delta_of(&nom, &tru, 3, "d");
    double worst = 0;
    for (int i = 0; i < l.num_kinematic; i++) {
        const kin_param *p = &l.param[i];
        identified += p->identified;
        if (p->joint == 0)
            continue;
        if (!p->identified) {
            fixed++;
            const int base_side =
                p->joint == 1 && (!strcmp(p->name, "theta") || !strcmp(p->name, "d"));
            const int tool_side = p->joint == nom.joints;
            const int d_pair = (p->joint == 2 || p->joint == 3) && !strcmp(p->name, "d");
            if (!base_side && !tool_side && !d_pair)
                fail_msg("%s%d fixed: not one the theory leaves to BASE/TOOL", p->name, p->joint);
            continue;
        }
        joint_identified++;
        double want = delta_of(&nom, &tru, p->joint, p->name);
        if (!strcmp(p->name, "d") && (p->joint == 2 || p->joint == 3))
            want = d23;
        const double got = p->estimate - p->nominal;
        const double z = fabs(got - want) / (p->std > 0 ? p->std : 1e-300);
        if (z > worst)
            worst = z;
        printf("  %-6s%d  truth %+.5f  estimate %+.5f  std %.2g  (%.1f std)\n", p->name, p->joint,
               want, got, p->std, z);
        if (z > 4.0 && fabs(got - want) > 1e-9)
            fail_msg("%s%d: estimate %.6g, truth %.6g, std %.3g", p->name, p->joint, got, want,
                     p->std);
    }
    printf("[%s] %d of %d identified (%d joint parameters, %d fixed); worst %.2f std; "
           "cross-validated %.4f mm, %.5f deg\n",
           S->name, identified, l.num_kinematic, joint_identified, fixed, worst, l.cv_position,
           l.cv_rotation / DEG);
    assert_int_equal(identified, 30);
    assert_int_equal(fixed, 7);

    /* BASE/TOOL against the truth: the kinematic solve's vs the BASE/TOOL-only solve's. */
    axyb_transform eff_base, eff_tool;
    effective_truth(&nom, &tru, &cell, &eff_base, &eff_tool);
    double kt, ktr, kb, kbr, bt, btr, bb, bbr;
    sys_errors(&l.tool, &eff_tool, &kt, &ktr);
    sys_errors(&l.base, &eff_base, &kb, &kbr);
    sys_errors(&bt_tool, &eff_tool, &bt, &btr);
    sys_errors(&bt_base, &eff_base, &bb, &bbr);
    double rt, rtr, rb, rbr;
    sys_errors(&bt_tool, &cell.tool_in_flange, &rt, &rtr);
    sys_errors(&bt_base, &cell.base_in_world, &rb, &rbr);
    printf("[%s] vs truth: kinematic TOOL %.4f mm %.5f deg, BASE %.4f mm %.5f deg; "
           "BASE/TOOL only (%d pairs) TOOL %.4f mm %.5f deg, BASE %.4f mm %.5f deg "
           "(vs --truth itself: TOOL %.4f mm, BASE %.4f mm)\n",
           S->name, kt, ktr, kb, kbr, used, bt, btr, bb, bbr, rt, rb);
    assert_true(kt < 0.1 && kb < 0.1);
    assert_true(kt < bt && kb < bb);
    assert_true(kt < rt && kb < rb);

predict:
    /* model.ini (model.urdf): parses, and predicts the true robot's tool at unseen
     * configurations. */
    assert_int_equal(stat(path, &sb), 0);
    char *mtext = read_text(path, &len);
    assert_non_null(mtext);
    axyb_robot_model cal;
    axyb_status st = axyb_model_load(path, mtext, len, &mo, &cal, &e);
    free(mtext);
    if (st != AXYB_OK)
        fail_msg("%s:%d: %s", path, e.line, e.message);
    static const double lo[6] = {-100, -160, -40, -120, -100, -160};
    static const double hi[6] = {100, -20, 140, 120, 100, 160};
    srand(1234);
    double worst_cal = 0, worst_nom = 0, sum_cal = 0;
    const int n_val = 30;
    for (int k = 0; k < n_val; k++) {
        double q[6];
        for (int j = 0; j < 6; j++)
            q[j] = DEG * (lo[j] + (hi[j] - lo[j]) * rand() / (double)RAND_MAX);
        axyb_transform truth, pc, pn;
        tool_pose(&tru, &cell.base_in_world, &cell.tool_in_flange, q, &truth);
        tool_pose(&cal, &l.base, &l.tool, q, &pc);
        tool_pose(&nom, &bt_eval_base, &bt_eval_tool, q, &pn);
        double ec, er, en, enr;
        sys_errors(&pc, &truth, &ec, &er);
        sys_errors(&pn, &truth, &en, &enr);
        sum_cal += ec;
        worst_cal = ec > worst_cal ? ec : worst_cal;
        worst_nom = en > worst_nom ? en : worst_nom;
    }
    printf(
        "[%s] tool at %d unseen configurations: calibrated model + published BASE/TOOL max %.4f mm "
        "(mean %.4f); nominal model + BASE/TOOL only max %.4f mm\n",
        S->name, n_val, worst_cal, sum_cal / n_val, worst_nom);
    assert_true(worst_nom > 0.3); /* the sim's robot is really off the model axybd has */
    assert_true(worst_cal < 0.1);
    assert_true(worst_cal < worst_nom);
}

int main(void)
{
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_daemon_kinematics)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
