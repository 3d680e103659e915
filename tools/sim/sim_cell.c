/* axyb-sim-cell: the simulated cell on LCM. Publishes the robot's joint states and the tracker's
 * poses of one simulated cell (simcell.h), paced by the real clock, so axybd can calibrate it
 * exactly as it would a real cell. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "axyb_auth.h"
#include "axyb/version.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "model_args.h"
#include "simcell.h"

typedef struct options {
    simcell_config cell;
    const char *truth;
    double joints_hz;
    double tracker_hz;
    double speed;
    const char *lcm_url;
    const char *joints_channel;
    const char *tracker_channel;
    int once;
    int quiet;
    const char *key_file; /* sign every message with this key (axyb_auth.h) */
    axyb_auth_key key;
    model_args margs; /* --model: the true robot (default the cell's puma560) */
} options;

static void print_transform(FILE *f, const char *name, const axyb_transform *t)
{
    fprintf(f, "  %s =\n", name);
    for (int r = 0; r < 3; r++)
        fprintf(f, "    [% .8f % .8f % .8f  % 11.4f]\n", t->R[3 * r], t->R[3 * r + 1],
                t->R[3 * r + 2], t->t[r]);
}

/* The truth from the bump on, so a log says what the calibration should now converge to. */
static void print_bumped(const simcell_config *cfg, double t)
{
    axyb_transform base, tool;
    simcell_bumped_truth(cfg, &base, &tool);
    fprintf(stderr, "axyb-sim-cell: bump at %.3f s; the truth is now\n", t);
    print_transform(stderr, "BASE = base_in_world", &base);
    print_transform(stderr, "TOOL = tool_in_flange", &tool);
}

static void usage(FILE *f)
{
    simcell_config d;
    simcell_config_default(&d);
    fprintf(f,
            "Usage: axyb-sim-cell [OPTION...]\n"
            "Publishes a simulated robot cell on LCM: joint states of a PUMA 560 moving through\n"
            "a plan of stations, and the tracker's poses of its tool, A = BASE * FK(q) * TOOL.\n"
            "Messages are paced by the real clock and stamped with CLOCK_REALTIME (utime, us).\n"
            "\n");
    simcell_options_help(f, SIMCELL_OPT_TRUTH | SIMCELL_OPT_PLAN);
    /* The true robot (issue 14: a perturbed model against axybd's nominal one). */
    fputs("  --model MODEL       the true robot: a built-in name, an INI model or a URDF\n"
          "                      (default puma560), e.g. a perturbed INI model while axybd has\n"
          "                      the nominal one ([solve] kinematics); --base-link, --tip-link\n"
          "                      and --length-unit as for every tool (axyb-solve --help)\n",
          f);
    fprintf(f,
            "  --speed F           simulated time runs F times faster than real time (default 1);\n"
            "                      message rates stay as given\n"
            "  --joints-hz HZ      joint state rate (default 250)\n"
            "  --tracker-hz HZ     tracker pose rate (default 200)\n");
    simcell_options_help(f, SIMCELL_OPT_TRACKER_NOISE | SIMCELL_OPT_JOINT_NOISE |
                                SIMCELL_OPT_DROPOUT | SIMCELL_OPT_EVENTS | SIMCELL_OPT_CONTINUOUS |
                                SIMCELL_OPT_BUMP);
    fprintf(f,
            "  --lcm-url URL       LCM URL (default: LCM_DEFAULT_URL, else LCM's default)\n"
            "  --joints-channel C  (default AXYB_JOINTS)\n"
            "  --tracker-channel C (default AXYB_TRACKER)\n"
            "  --key-file F        sign every message with the key in F (axybd's [lcm] key_file;\n"
            "                      axyb-command --new-key F writes one)\n"
            "  --once              exit after one pass through the plan (default: repeat it;\n"
            "                      --motion continuous always exits after --seconds)\n"
            "  --quiet             no progress lines on stderr\n"
            "  --help              this text\n"
            "  --version           the version\n"
            "\n"
            "Default truth: BASE and TOOL of eq. (41a), (41b) of Zhuang, Roth & Sudhakar (1994),\n"
            "orthonormalised (nearest rotation); lengths in mm:\n");
    print_transform(f, "BASE = base_in_world = T_world_base", &d.base_in_world);
    print_transform(f, "TOOL = tool_in_flange = T_flange_tool", &d.tool_in_flange);
    fprintf(f, "Exit status: 0 after the plan (--once) or on SIGINT/SIGTERM, 1 on error, 2 on "
               "bad usage.\n");
}

/* A simulator option's number: the shared parser, its error on stderr. */
static int parse_double(const char *opt, const char *s, double lo, double hi, double *out)
{
    char err[160];
    if (simcell_parse_double(opt, s, lo, hi, out, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-cell: %s\n", err);
        return -1;
    }
    return 0;
}

/* getopt value of every option simcell_option handles (outside the char range). */
#define OPT_CELL 256

static int options_parse(int argc, char **argv, options *o)
{
    static const struct option longs[] = {{"truth", required_argument, 0, OPT_CELL},
                                          {"seed", required_argument, 0, OPT_CELL},
                                          {"stations", required_argument, 0, OPT_CELL},
                                          {"dwell", required_argument, 0, OPT_CELL},
                                          {"move", required_argument, 0, OPT_CELL},
                                          {"speed", required_argument, 0, 'x'},
                                          {"joints-hz", required_argument, 0, 'J'},
                                          {"tracker-hz", required_argument, 0, 'T'},
                                          {"noise-rot", required_argument, 0, OPT_CELL},
                                          {"noise-pos", required_argument, 0, OPT_CELL},
                                          {"joint-noise", required_argument, 0, OPT_CELL},
                                          {"dropout", required_argument, 0, OPT_CELL},
                                          {"moving-station", required_argument, 0, OPT_CELL},
                                          {"creep", required_argument, 0, OPT_CELL},
                                          {"hidden-station", required_argument, 0, OPT_CELL},
                                          {"motion", required_argument, 0, OPT_CELL},
                                          {"seconds", required_argument, 0, OPT_CELL},
                                          {"time-offset-ms", required_argument, 0, OPT_CELL},
                                          {"jitter-ms", required_argument, 0, OPT_CELL},
                                          {"bump-at", required_argument, 0, OPT_CELL},
                                          {"bump", required_argument, 0, OPT_CELL},
                                          {"tool-bump", required_argument, 0, OPT_CELL},
                                          {"lcm-url", required_argument, 0, 'u'},
                                          {"joints-channel", required_argument, 0, 'j'},
                                          {"tracker-channel", required_argument, 0, 'a'},
                                          {"key-file", required_argument, 0, 'k'},
                                          {"once", no_argument, 0, '1'},
                                          {"quiet", no_argument, 0, 'Q'},
                                          {"help", no_argument, 0, 'h'},
                                          MODEL_ARGS_LONGOPTS,
                                          {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    simcell_config_default(&o->cell);
    o->joints_hz = 250;
    o->tracker_hz = 200;
    o->speed = 1;
    o->joints_channel = "AXYB_JOINTS";
    o->tracker_channel = "AXYB_TRACKER";
    model_args_init(&o->margs);
    int c, idx;
    char err[160];
    while ((c = getopt_long(argc, argv, "h", longs, &idx)) != -1) {
        const char *name = c == '?' || c == 'h' ? "" : longs[idx].name;
        int bad = 0;
        switch (c) {
        case OPT_CELL:
            bad = simcell_option(name, optarg, &o->cell, &o->truth, err, sizeof err) != 1;
            if (bad)
                fprintf(stderr, "axyb-sim-cell: %s\n", err);
            break;
        case 'x':
            bad = parse_double(name, optarg, 1e-3, 1e3, &o->speed);
            break;
        case 'J':
            bad = parse_double(name, optarg, 0.1, 1e5, &o->joints_hz);
            break;
        case 'T':
            bad = parse_double(name, optarg, 0.1, 1e5, &o->tracker_hz);
            break;
        case 'u':
            o->lcm_url = optarg;
            break;
        case 'j':
            o->joints_channel = optarg;
            break;
        case 'a':
            o->tracker_channel = optarg;
            break;
        case 'k':
            o->key_file = optarg;
            break;
        case '1':
            o->once = 1;
            break;
        case 'Q':
            o->quiet = 1;
            break;
        case 'h':
            usage(stdout);
            exit(0);
        default:
            bad = model_args_option(&o->margs, c, optarg, "axyb-sim-cell") != 1;
            break;
        }
        if (bad) {
            fprintf(stderr, "Try 'axyb-sim-cell --help'.\n");
            return -1;
        }
    }
    /* Jitter beyond half a tracker period would reorder the stamps: a different publisher to
     * axybd (a utime that does not increase), not a jittery clock. */
    if (o->cell.jitter_ms >= 500.0 / o->tracker_hz) {
        fprintf(stderr,
                "axyb-sim-cell: --jitter-ms: %g ms is not below half the tracker period (%g ms "
                "at --tracker-hz %g)\nTry 'axyb-sim-cell --help'.\n",
                o->cell.jitter_ms, 500.0 / o->tracker_hz, o->tracker_hz);
        return -1;
    }
    if (optind < argc) {
        fprintf(stderr, "axyb-sim-cell: unexpected argument '%s'\nTry 'axyb-sim-cell --help'.\n",
                argv[optind]);
        return -1;
    }
    return 0;
}

static int64_t clock_ns(clockid_t id)
{
    struct timespec ts;
    clock_gettime(id, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void publish_joints(lcm_t *lcm, const char *channel, const joint_sample *s,
                           const axyb_auth_key *key)
{
    axyb_joint_state_t m = {0};
    m.utime = s->utime;
    m.robot_id = (char *)s->robot_id;
    m.num_joints = (int16_t)s->num_joints;
    m.position = (double *)s->position;
    m.num_velocities = s->has_velocity ? (int16_t)s->num_joints : 0;
    m.velocity = (double *)s->velocity;
    if (key)
        axyb_auth_sign_joints(key, &m);
    axyb_joint_state_t_publish(lcm, channel, &m);
}

static void publish_tracker(lcm_t *lcm, const char *channel, const tracker_sample *s,
                            const axyb_auth_key *key)
{
    axyb_tracker_pose_t m = {0};
    m.utime = s->utime;
    m.tracker_id = (char *)s->tracker_id;
    m.target_id = (char *)s->target_id;
    m.frame = s->frame;
    memcpy(m.position, s->position, sizeof m.position);
    memcpy(m.orientation, s->orientation, sizeof m.orientation);
    m.error_rms = s->error_rms;
    m.visible = s->visible ? 1 : 0;
    if (key)
        axyb_auth_sign_tracker(key, &m);
    axyb_tracker_pose_t_publish(lcm, channel, &m);
}

/* Publishes the plan (repeatedly unless --once) until it ends or a signal arrives. Two periodic
 * streams share one thread: sleep to the earlier absolute deadline, publish, advance it. */
static int run(const options *o, simcell *cell, lcm_t *lcm, int sigfd)
{
    const int64_t jp = (int64_t)(1e9 / o->joints_hz), tp = (int64_t)(1e9 / o->tracker_hz);
    const double duration = simcell_duration(cell);
    int64_t start = clock_ns(CLOCK_MONOTONIC);
    int64_t next_j = start, next_t = start;
    int last_station = -2, pass = 0;
    int64_t last_stamp = 0; /* the tracker's */
    joint_sample js;
    tracker_sample ts;
    for (;;) {
        int64_t deadline = next_j < next_t ? next_j : next_t;
        struct timespec d = {deadline / 1000000000, deadline % 1000000000};
        int rc;
        while ((rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &d, NULL)) == EINTR)
            ;
        struct signalfd_siginfo si;
        if (read(sigfd, &si, sizeof si) == (ssize_t)sizeof si) {
            if (!o->quiet)
                fprintf(stderr, "axyb-sim-cell: %s, stopping\n", strsignal((int)si.ssi_signo));
            return 0;
        }
        int64_t now = clock_ns(CLOCK_MONOTONIC);
        double t = o->speed * (double)(now - start) * 1e-9;
        if (t > duration) {
            if (o->cell.motion == SIMCELL_MOTION_CONTINUOUS) {
                if (!o->quiet)
                    fprintf(stderr, "axyb-sim-cell: continuous motion done (%.1f s)\n", duration);
                return 0;
            }
            if (o->once) {
                if (!o->quiet)
                    fprintf(stderr, "axyb-sim-cell: plan done (%d stations, %.1f s simulated)\n",
                            o->cell.stations, duration);
                return 0;
            }
            /* Repeat the same plan from its start. */
            start += (int64_t)(duration / o->speed * 1e9);
            t -= duration;
            pass++;
        }
        int64_t utime = clock_ns(CLOCK_REALTIME) / 1000;
        if (!o->quiet && o->cell.motion == SIMCELL_MOTION_CONTINUOUS) {
            if ((int)(t / 10.0) != last_station)
                fprintf(stderr, "axyb-sim-cell: continuous motion, %.0f of %.0f s\n", t, duration);
            last_station = (int)(t / 10.0);
        } else if (!o->quiet) {
            int k = simcell_station_at(cell, t);
            if (k != last_station && k >= 0)
                fprintf(stderr, "axyb-sim-cell: pass %d station %d/%d%s%s\n", pass + 1, k + 1,
                        o->cell.stations, k == o->cell.moving_station ? " (robot creeps)" : "",
                        k == o->cell.hidden_station ? " (target hidden)" : "");
            last_station = k;
        }
        if (now >= next_j) {
            simcell_joints(cell, t, utime, &js);
            publish_joints(lcm, o->joints_channel, &js, o->key_file ? &o->key : NULL);
            /* Skip missed periods rather than bursting to catch up. */
            do
                next_j += jp;
            while (next_j <= now);
        }
        if (now >= next_t) {
            int was = simcell_bumped(cell);
            simcell_tracker_offset(cell, t, utime, o->speed, &ts);
            /* A send late for its period (a loaded host) comes less than a period after the
             * last one, and the jitter could then stamp it before that one: axybd would count it
             * as another publisher's. The stamps stay increasing, as --jitter-ms promises. */
            if (ts.utime <= last_stamp)
                ts.utime = last_stamp + 1;
            last_stamp = ts.utime;
            if (!was && simcell_bumped(cell) && !o->quiet)
                print_bumped(&o->cell, t);
            publish_tracker(lcm, o->tracker_channel, &ts, o->key_file ? &o->key : NULL);
            do
                next_t += tp;
            while (next_t <= now);
        }
    }
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-sim-cell " AXYB_VERSION_STRING "\n");
        return 0;
    }
    options o;
    if (options_parse(argc, argv, &o) != 0)
        return 2;
    char err[512];
    if (o.key_file && axyb_auth_key_load(o.key_file, &o.key, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-cell: %s\n", err);
        return 1;
    }
    if (o.margs.model != NULL && model_args_load(&o.margs, "axyb-sim-cell", &o.cell.model) != 0)
        return 1;
    if (o.truth && simcell_load_truth(o.truth, &o.cell, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-cell: truth: %s\n", err);
        return 1;
    }
    simcell *cell;
    if (simcell_create(&o.cell, &cell, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-cell: %s\n", err);
        return 1;
    }
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    int sigfd = signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC);
    if (sigfd < 0) {
        fprintf(stderr, "axyb-sim-cell: signalfd: %s\n", strerror(errno));
        simcell_destroy(cell);
        return 1;
    }
    /* NULL: LCM's default URL, which honours LCM_DEFAULT_URL. */
    lcm_t *lcm = lcm_create(o.lcm_url);
    if (!lcm) {
        fprintf(stderr, "axyb-sim-cell: cannot open LCM %s\n",
                o.lcm_url ? o.lcm_url
                          : (getenv("LCM_DEFAULT_URL") ? getenv("LCM_DEFAULT_URL") : "(default)"));
        close(sigfd);
        simcell_destroy(cell);
        return 1;
    }
    if (!o.quiet && o.cell.motion == SIMCELL_MOTION_CONTINUOUS)
        fprintf(stderr,
                "axyb-sim-cell: seed %" PRIu64 ", continuous motion %g s, speed %g, joints %g Hz "
                "on %s, tracker %g Hz on %s, tracker stamps late %g ms, jitter U[-%g, %g] ms\n",
                o.cell.seed, o.cell.seconds, o.speed, o.joints_hz, o.joints_channel, o.tracker_hz,
                o.tracker_channel, o.cell.time_offset_ms, o.cell.jitter_ms, o.cell.jitter_ms);
    else if (!o.quiet)
        fprintf(stderr,
                "axyb-sim-cell: seed %" PRIu64 ", %d stations, dwell %g s, move %g s, speed %g, "
                "joints %g Hz on %s, tracker %g Hz on %s, plan %.1f s\n",
                o.cell.seed, o.cell.stations, o.cell.dwell_s, o.cell.move_s, o.speed, o.joints_hz,
                o.joints_channel, o.tracker_hz, o.tracker_channel,
                simcell_duration(cell) / o.speed);
    int rc = run(&o, cell, lcm, sigfd);
    lcm_destroy(lcm);
    close(sigfd);
    simcell_destroy(cell);
    return rc;
}
