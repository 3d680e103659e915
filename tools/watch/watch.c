/* axyb-watch: follows axybd's calibration on LCM and prints, for each one published, how far
 * TOOL and BASE are from a known truth (the simulated cell's), and axybd's guidance (the
 * predicted tool-point error, the target, the next station). The README's demo uses it to show
 * the calibration converging; its exit status says whether it did. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "axyb/version.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "axyb_guidance_t.h"
#include "simcell.h"

#define RAD2DEG (180.0 / M_PI)

typedef struct watch {
    axyb_transform tool_true, base_true;
    double tol_pos, tol_rot_deg;
    int want_pairs;
    int calibrations; /* received */
    int last_ok;      /* last calibration within tolerance */
    int last_pairs;
    int done;
    int status_pairs, status_rejected; /* last status printed */
    char status_state[32];
    int status_needed;
    double status_std;
} watch;

static void usage(FILE *f)
{
    fprintf(f,
            "Usage: axyb-watch [OPTION...]\n"
            "Prints each calibration axybd publishes (AXYB_CALIBRATION) against a known truth:\n"
            "position (mm) and rotation (deg) errors of TOOL (tool_in_flange) and BASE\n"
            "(base_in_world), the pair count and the residual RMS; axybd's guidance\n"
            "(AXYB_GUIDANCE: predicted tool-point error, target, stations still needed, the\n"
            "next suggested joints); and axybd's status changes.\n"
            "\n"
            "  --truth FILE          the truth, a calibration.json-shaped file (default: the\n"
            "                        default truth of axyb-sim-cell, eq. (41) of the paper)\n"
            "  --pairs N             stop once a calibration from N or more pairs arrived\n"
            "  --timeout S           stop after S seconds (default 120)\n"
            "  --tol-pos MM          position tolerance for TOOL and BASE (default 0.1)\n"
            "  --tol-rot DEG         rotation tolerance for TOOL and BASE (default 0.01)\n"
            "  --lcm-url URL         LCM URL (default: LCM_DEFAULT_URL, else LCM's default)\n"
            "  --help                this text\n"
            "  --version             the version\n"
            "\n"
            "Exit status: 0 if the last calibration received is within both tolerances, 1 if it\n"
            "is not, 3 if none arrived, 2 on bad usage or error.\n");
}

static void pose_to_transform(const axyb_pose_t *p, axyb_transform *out, int *ok)
{
    axyb_quat q = {p->orientation[0], p->orientation[1], p->orientation[2], p->orientation[3]};
    axyb_error err;
    *ok = axyb_transform_from_quat(&q, p->position, 1e-6, out, &err) == AXYB_OK;
}

static double distance(const double a[3], const double b[3])
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static void on_calibration(const lcm_recv_buf_t *rb, const char *ch, const axyb_calibration_t *m,
                           void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    axyb_transform tool, base;
    int ok_t, ok_b;
    pose_to_transform(&m->tool_in_flange, &tool, &ok_t);
    pose_to_transform(&m->base_in_world, &base, &ok_b);
    w->calibrations++;
    w->last_pairs = m->num_pairs;
    if (m->status != AXYB_CALIBRATION_T_STATUS_OK || !ok_t || !ok_b) {
        printf("%4d pairs  status %d (%s): %s\n", m->num_pairs, m->status, m->method,
               m->diagnostics);
        w->last_ok = 0;
    } else {
        double tp = distance(tool.t, w->tool_true.t);
        double tr = axyb_rotation_angle_between(tool.R, w->tool_true.R) * RAD2DEG;
        double bp = distance(base.t, w->base_true.t);
        double br = axyb_rotation_angle_between(base.R, w->base_true.R) * RAD2DEG;
        w->last_ok =
            tp <= w->tol_pos && bp <= w->tol_pos && tr <= w->tol_rot_deg && br <= w->tol_rot_deg;
        printf("%4d pairs  TOOL %9.4f mm %9.5f deg   BASE %9.4f mm %9.5f deg   rms %.4f mm "
               "%.5f deg  %-6s %s\n",
               m->num_pairs, tp, tr, bp, br, m->rms_position, m->rms_rotation * RAD2DEG, m->method,
               w->last_ok ? "within" : "outside");
    }
    fflush(stdout);
    if (w->want_pairs > 0 && m->num_pairs >= w->want_pairs)
        w->done = 1;
}

static void on_status(const lcm_recv_buf_t *rb, const char *ch, const axyb_daemon_status_t *m,
                      void *user)
{
    (void)rb;
    (void)ch;
    watch *w = user;
    if (m->pairs == w->status_pairs && m->stations_rejected == w->status_rejected &&
        strcmp(m->state, w->status_state) == 0 && m->stations_needed == w->status_needed &&
        m->predicted_std_max == w->status_std)
        return;
    w->status_pairs = m->pairs;
    w->status_rejected = m->stations_rejected;
    w->status_needed = m->stations_needed;
    w->status_std = m->predicted_std_max;
    snprintf(w->status_state, sizeof w->status_state, "%s", m->state);
    char pred[160] = "";
    if (m->predicted_std_max > 0 || m->target_std_pos > 0)
        snprintf(pred, sizeof pred, ", predicted %.4g mm max (%.4g RMS), target %.4g, %d needed",
                 m->predicted_std_max, m->predicted_std_rms, m->target_std_pos, m->stations_needed);
    printf("status: %s, %d pairs, %d stations rejected%s%s%s\n", m->state, m->pairs,
           m->stations_rejected, m->stations_rejected ? ", last: " : "",
           m->stations_rejected ? m->last_rejection : "", pred);
    fflush(stdout);
}

static void on_guidance(const lcm_recv_buf_t *rb, const char *ch, const axyb_guidance_t *m,
                        void *user)
{
    (void)rb;
    (void)ch;
    (void)user;
    printf("guidance: %d pairs, predicted %.4g mm max (%.4g RMS)%s%s: %s\n", m->pairs,
           m->predicted_std_max, m->predicted_std_rms,
           m->target_std_pos > 0 ? (m->target_met ? ", target met" : ", target not met") : "",
           m->num_joints > 0 ? ", next joints suggested" : "", m->text);
    fflush(stdout);
}

static int parse_number(const char *opt, const char *s, double lo, double hi, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !(v >= lo && v <= hi)) {
        fprintf(stderr, "axyb-watch: --%s: '%s' is not a number in [%g, %g]\n", opt, s, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-watch " AXYB_VERSION_STRING "\n");
        return 0;
    }
    static const struct option longs[] = {
        {"truth", required_argument, 0, 't'},   {"pairs", required_argument, 0, 'n'},
        {"timeout", required_argument, 0, 'T'}, {"tol-pos", required_argument, 0, 'p'},
        {"tol-rot", required_argument, 0, 'r'}, {"lcm-url", required_argument, 0, 'u'},
        {"help", no_argument, 0, 'h'},          {0, 0, 0, 0}};
    watch w = {.tol_pos = 0.1, .tol_rot_deg = 0.01, .status_pairs = -1, .status_needed = -2};
    const char *truth = NULL, *url = NULL;
    double timeout = 120, pairs = 0;
    int c, idx;
    while ((c = getopt_long(argc, argv, "h", longs, &idx)) != -1) {
        int bad = 0;
        switch (c) {
        case 't':
            truth = optarg;
            break;
        case 'n':
            bad = parse_number("pairs", optarg, 1, 100000, &pairs);
            break;
        case 'T':
            bad = parse_number("timeout", optarg, 0.1, 1e6, &timeout);
            break;
        case 'p':
            bad = parse_number("tol-pos", optarg, 0, 1e9, &w.tol_pos);
            break;
        case 'r':
            bad = parse_number("tol-rot", optarg, 0, 180, &w.tol_rot_deg);
            break;
        case 'u':
            url = optarg;
            break;
        case 'h':
            usage(stdout);
            return 0;
        default:
            bad = 1;
        }
        if (bad) {
            fprintf(stderr, "Try 'axyb-watch --help'.\n");
            return 2;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "axyb-watch: unexpected argument '%s'\n", argv[optind]);
        return 2;
    }
    w.want_pairs = (int)pairs;
    simcell_config cell;
    simcell_config_default(&cell);
    char err[512];
    if (truth && simcell_load_truth(truth, &cell, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-watch: truth: %s\n", err);
        return 2;
    }
    w.tool_true = cell.tool_in_flange;
    w.base_true = cell.base_in_world;

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    int sigfd = signalfd(-1, &mask, SFD_CLOEXEC);
    lcm_t *lcm = lcm_create(url);
    if (sigfd < 0 || !lcm) {
        fprintf(stderr, "axyb-watch: cannot set up %s\n", sigfd < 0 ? "signalfd" : "LCM");
        return 2;
    }
    axyb_calibration_t_subscription_t *sc =
        axyb_calibration_t_subscribe(lcm, "AXYB_CALIBRATION", on_calibration, &w);
    axyb_daemon_status_t_subscription_t *ss =
        axyb_daemon_status_t_subscribe(lcm, "AXYB_STATUS", on_status, &w);
    axyb_guidance_t_subscription_t *sg =
        axyb_guidance_t_subscribe(lcm, "AXYB_GUIDANCE", on_guidance, &w);
    printf("axyb-watch: errors of each published calibration against the truth "
           "(tolerance %g mm, %g deg)\n",
           w.tol_pos, w.tol_rot_deg);
    double end = now_s() + timeout;
    while (!w.done) {
        double left = end - now_s();
        if (left <= 0)
            break;
        struct pollfd fds[2] = {{lcm_get_fileno(lcm), POLLIN, 0}, {sigfd, POLLIN, 0}};
        int n = poll(fds, 2, (int)(left * 1000) + 1);
        if (n < 0 && errno != EINTR)
            break;
        if (fds[1].revents)
            break;
        if (fds[0].revents & POLLIN)
            lcm_handle(lcm);
    }
    axyb_calibration_t_unsubscribe(lcm, sc);
    axyb_daemon_status_t_unsubscribe(lcm, ss);
    axyb_guidance_t_unsubscribe(lcm, sg);
    lcm_destroy(lcm);
    close(sigfd);
    if (w.calibrations == 0) {
        printf("axyb-watch: no calibration received\n");
        return 3;
    }
    printf("axyb-watch: last calibration (%d pairs) %s tolerance\n", w.last_pairs,
           w.last_ok ? "within" : "OUTSIDE");
    return w.last_ok ? 0 : 1;
}
