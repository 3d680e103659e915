/* axyb-sim-can: the simulated robot's CANopen joint encoders. Each cycle is a SYNC (COB-ID
 * 0x080) followed by one TPDO1 per joint carrying the CiA 402 position actual value (0x6064,
 * INT32 counts, little-endian) of the joint angles of the simulated cell (simcell.h, same
 * --truth/--seed as axyb-sim-cell). Frames go to a datagram descriptor (tests: this kernel has no
 * AF_CAN), a candump -L log, or a real SocketCAN interface where one exists. */
#include <errno.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "axyb/version.h"
#include "candump.h"
#include "canopen_decode.h"
#include "canopen_socket.h"
#include "simcell.h"

#define PROG         "axyb-sim-can"
#define FRAME_GAP_US 150 /* an 8-byte frame at 1 Mbit/s with stuffing takes ~130 us */

typedef enum output { OUT_NONE, OUT_FD, OUT_CANDUMP, OUT_INTERFACE } output;

typedef struct options {
    simcell_config cell;
    const char *truth;
    output out;
    int fd;
    const char *path;
    const char *ifname;
    const char *log_ifname;
    double rate;
    double duration; /* < 0: the plan's */
    double counts_per_rev;
    int first_node;
    int sync;
    int answer_sync;
    int fast;
    int64_t start_utime;
    int quiet;
} options;

static void usage(FILE *f)
{
    fprintf(f,
            "Usage: " PROG " [OPTION]... (--fd N | --candump FILE | --interface IF)\n"
            "Writes the CANopen frames of a simulated robot's joint encoders: per cycle a SYNC\n"
            "(0x080), then for joint j (1-based) a TPDO1 from node first-node+j-1 (COB-ID\n"
            "0x180+node) whose bytes 0..3 hold the position actual value 0x6064 as INT32 counts,\n"
            "little-endian: counts = round(q * counts-per-rev / 2pi). The joint angles are the\n"
            "simulated cell's (same --truth/--seed/plan as axyb-sim-cell).\n"
            "\n"
            "Output, exactly one of:\n"
            "  --fd N              a datagram socket (SOCK_SEQPACKET/SOCK_DGRAM/CAN_RAW): one\n"
            "                      16-byte struct can_frame per datagram\n"
            "  --candump FILE      a candump -L log ('-' = stdout); timestamps are simulated\n"
            "                      (from --start-utime), never paced\n"
            "  --interface IF      a SocketCAN interface (CAN_RAW); needs a kernel with AF_CAN\n"
            "\n");
    simcell_options_help(f, SIMCELL_OPT_TRUTH | SIMCELL_OPT_PLAN | SIMCELL_OPT_JOINT_NOISE |
                                SIMCELL_OPT_BUMP);
    fprintf(f,
            "                      (a bump moves the tracker or the tool, not the joints: the\n"
            "                      frames are the same; taken so that every simulator of one\n"
            "                      cell takes the same options, and logged when it happens)\n"
            "  --rate HZ           SYNC cycles per second (default 250)\n"
            "  --duration S        simulated seconds (default: the plan, stations * (dwell+move))\n"
            "  --counts-per-rev N  encoder counts per joint revolution (default 1048576 = 2^20,\n"
            "                      the canopen driver's default counts_per_rev)\n"
            "  --first-node N      node id of joint 1 (default 1)\n"
            "  --no-sync           no SYNC frames (for the driver's sync = off window mode)\n"
            "  --answer-sync       send no SYNC; wait for SYNC frames on --fd/--interface and\n"
            "                      answer each with the TPDOs of that instant (the driver is the\n"
            "                      SYNC producer, sync_hz > 0); ends after --duration seconds\n"
            "  --fast              --fd/--interface: do not pace cycles by the real clock\n"
            "  --start-utime US    time of the first cycle in a candump log, microseconds since\n"
            "                      the epoch (default 1700000000000000: logs are reproducible);\n"
            "                      on --fd/--interface the receiver stamps frames itself\n"
            "  --log-ifname NAME   interface name written in candump lines (default can0)\n"
            "  --quiet             no summary on stderr\n"
            "  --help              this text\n"
            "  --version           the version\n"
            "\n"
            "The canopen driver reads these frames with its defaults (joints = 6 for the\n"
            "PUMA 560, counts_per_rev = 1048576, jointK = node=K pdo=1 byte=0 with --first-node\n"
            "1, sync = on; sync = off with --no-sync; sync_hz > 0 with --answer-sync). Its\n"
            "options (axyb-bridge canopen --opt KEY=VALUE, or the daemon's [joints] section\n"
            "with source = canopen; drivers/canopen/canopen.h has the details):\n"
            "  interface = IF | candump = FILE | fd = N    the input, exactly one\n"
            "  candump_pace = realtime | fast              replay pace (default realtime)\n"
            "  joints = N                                  1..16 (default 6)\n"
            "  counts_per_rev = C                          default scale 2pi/C (default 2^20)\n"
            "  jointK = node=K pdo=1 byte=0 scale=S|counts_per_rev=C sign=+1 offset_rad=0\n"
            "                                              q = sign * counts * scale + offset_rad\n"
            "  sync = on | off                             SYNC cycles or time windows\n"
            "  sync_hz = F                                 > 0: the driver produces SYNC\n"
            "  window_us = 2000                            cycle window when sync = off\n"
            "  timeout_ms = 500                            link down without TPDOs\n"
            "  robot_id = NAME                             copied into every sample\n"
            "\n"
            "Exit status: 0 after --duration or on SIGINT/SIGTERM, 1 on error (including a\n"
            "receiver that went away, or no AF_CAN for --interface), 2 on bad usage.\n");
}

/* A simulator option's number: the shared parsers, their error on stderr. */
static int parse_double(const char *opt, const char *s, double lo, double hi, double *out)
{
    char err[160];
    if (simcell_parse_double(opt, s, lo, hi, out, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return -1;
    }
    return 0;
}

static int parse_long(const char *opt, const char *s, long lo, long hi, long *out)
{
    char err[160];
    if (simcell_parse_long(opt, s, lo, hi, out, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return -1;
    }
    return 0;
}

/* getopt value of every option simcell_option handles (outside the char range). */
#define OPT_CELL 256

static int set_output(options *o, output out)
{
    if (o->out != OUT_NONE) {
        fprintf(stderr, PROG ": give one of --fd, --candump, --interface\n");
        return -1;
    }
    o->out = out;
    return 0;
}

static int options_parse(int argc, char **argv, options *o)
{
    static const struct option longs[] = {{"fd", required_argument, 0, 'F'},
                                          {"candump", required_argument, 0, 'C'},
                                          {"interface", required_argument, 0, 'I'},
                                          {"truth", required_argument, 0, OPT_CELL},
                                          {"seed", required_argument, 0, OPT_CELL},
                                          {"stations", required_argument, 0, OPT_CELL},
                                          {"dwell", required_argument, 0, OPT_CELL},
                                          {"move", required_argument, 0, OPT_CELL},
                                          {"joint-noise", required_argument, 0, OPT_CELL},
                                          {"bump-at", required_argument, 0, OPT_CELL},
                                          {"bump", required_argument, 0, OPT_CELL},
                                          {"tool-bump", required_argument, 0, OPT_CELL},
                                          {"rate", required_argument, 0, 'r'},
                                          {"duration", required_argument, 0, 'D'},
                                          {"counts-per-rev", required_argument, 0, 'c'},
                                          {"first-node", required_argument, 0, 'n'},
                                          {"no-sync", no_argument, 0, 'S'},
                                          {"answer-sync", no_argument, 0, 'A'},
                                          {"fast", no_argument, 0, 'f'},
                                          {"start-utime", required_argument, 0, 'u'},
                                          {"log-ifname", required_argument, 0, 'L'},
                                          {"quiet", no_argument, 0, 'Q'},
                                          {"help", no_argument, 0, 'h'},
                                          {0, 0, 0, 0}};
    memset(o, 0, sizeof *o);
    simcell_config_default(&o->cell);
    o->fd = -1;
    o->rate = 250;
    o->duration = -1;
    o->counts_per_rev = 1048576;
    o->first_node = 1;
    o->sync = 1;
    o->start_utime = 1700000000000000LL;
    o->log_ifname = "can0";
    int c, idx;
    long l;
    while ((c = getopt_long(argc, argv, "h", longs, &idx)) != -1) {
        const char *name = c == '?' || c == 'h' ? "" : longs[idx].name;
        int bad = 0;
        switch (c) {
        case 'F':
            bad = set_output(o, OUT_FD) || parse_long(name, optarg, 0, 1000000, &l);
            o->fd = (int)l;
            break;
        case 'C':
            bad = set_output(o, OUT_CANDUMP);
            o->path = optarg;
            break;
        case 'I':
            bad = set_output(o, OUT_INTERFACE);
            if (!bad && (optarg[0] == '\0' || strlen(optarg) >= IF_NAMESIZE)) {
                fprintf(stderr, PROG ": --interface: '%s' is not an interface name\n", optarg);
                bad = 1;
            }
            o->ifname = optarg;
            break;
        case OPT_CELL: {
            char err[160];
            bad = simcell_option(name, optarg, &o->cell, &o->truth, err, sizeof err) != 1;
            if (bad)
                fprintf(stderr, PROG ": %s\n", err);
            break;
        }
        case 'r':
            bad = parse_double(name, optarg, 0.1, 10000, &o->rate);
            break;
        case 'D':
            bad = parse_double(name, optarg, 0, 1e7, &o->duration);
            break;
        case 'c':
            bad = parse_double(name, optarg, 1, 4294967296.0, &o->counts_per_rev);
            break;
        case 'n':
            bad = parse_long(name, optarg, 1, CANOPEN_NODE_MAX, &l);
            o->first_node = (int)l;
            break;
        case 'S':
            o->sync = 0;
            break;
        case 'A':
            o->answer_sync = 1;
            break;
        case 'f':
            o->fast = 1;
            break;
        case 'u': {
            char *end;
            errno = 0;
            long long v = strtoll(optarg, &end, 10);
            bad = errno || end == optarg || *end || v < 0;
            if (bad)
                fprintf(stderr, PROG ": --start-utime: '%s' is not microseconds >= 0\n", optarg);
            o->start_utime = v;
            break;
        }
        case 'L':
            if (optarg[0] == '\0' || strlen(optarg) >= IF_NAMESIZE) {
                fprintf(stderr, PROG ": --log-ifname: '%s' is not an interface name\n", optarg);
                bad = 1;
            }
            o->log_ifname = optarg;
            break;
        case 'Q':
            o->quiet = 1;
            break;
        case 'h':
            usage(stdout);
            exit(0);
        default:
            bad = 1;
            break;
        }
        if (bad) {
            fprintf(stderr, "Try '" PROG " --help'.\n");
            return -1;
        }
    }
    if (optind < argc) {
        fprintf(stderr, PROG ": unexpected argument '%s'\nTry '" PROG " --help'.\n", argv[optind]);
        return -1;
    }
    if (o->out == OUT_NONE) {
        fprintf(stderr, PROG ": no output: give --fd N, --candump FILE or --interface IF\n"
                             "Try '" PROG " --help'.\n");
        return -1;
    }
    if (o->answer_sync && o->out == OUT_CANDUMP) {
        fprintf(stderr,
                PROG ": --answer-sync needs --fd or --interface (a log cannot send SYNC)\n");
        return -1;
    }
    return 0;
}

typedef struct sim {
    options o;
    simcell *cell;
    int n; /* joints */
    canopen_joint_map jm[SAMPLE_MAX_JOINTS];
    int fd;
    FILE *log;
    int sigfd;
    uint64_t frames, cycles;
} sim;

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* Blocking send: a slow reader slows us down rather than losing frames. CAN_RAW reports a full
 * transmit queue as ENOBUFS instead of blocking, so that is retried after a pause. */
static int put_frame(sim *s, const struct can_frame *f, int64_t utime)
{
    s->frames++;
    if (s->log != NULL) {
        candump_record r;
        memset(&r, 0, sizeof r);
        r.utime = utime;
        snprintf(r.ifname, sizeof r.ifname, "%s", s->o.log_ifname);
        r.frame = *f;
        char line[80];
        if (candump_format_line(&r, line, sizeof line) < 0 || fputs(line, s->log) == EOF) {
            fprintf(stderr, PROG ": writing %s: %s\n", s->o.path, strerror(errno));
            return -1;
        }
        return 0;
    }
    for (int tries = 0;; tries++) {
        ssize_t w = send(s->fd, f, sizeof *f, MSG_NOSIGNAL);
        if (w == (ssize_t)sizeof *f)
            return 0;
        if (w < 0 && errno == EINTR)
            continue;
        if (w < 0 && errno == ENOBUFS && tries < 1000) {
            struct timespec ts = {0, 1000000};
            nanosleep(&ts, NULL);
            continue;
        }
        if (w < 0 && (errno == EPIPE || errno == ECONNREFUSED || errno == ECONNRESET))
            fprintf(stderr, PROG ": the receiver went away (%s)\n", strerror(errno));
        else
            fprintf(stderr, PROG ": send: %s\n", w < 0 ? strerror(errno) : "short write");
        return -1;
    }
}

/* One cycle at simulated time t: [SYNC], then every joint's TPDO1. */
static int put_cycle(sim *s, double t, int64_t utime, int with_sync)
{
    joint_sample js;
    simcell_joints(s->cell, t, utime, &js);
    simcell_announce_bump(s->cell, t, PROG, s->o.quiet ? NULL : stderr);
    if (with_sync) {
        struct can_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = CANOPEN_SYNC_COB;
        if (put_frame(s, &f, utime) < 0)
            return -1;
    }
    for (int j = 0; j < s->n; j++) {
        struct can_frame f;
        memset(&f, 0, sizeof f);
        f.can_id = canopen_tpdo_cob(1, s->jm[j].node);
        f.len = 4;
        if (canopen_encode_joint(&s->jm[j], js.position[j], f.data) < 0) {
            fprintf(stderr, PROG ": joint %d: %g rad does not fit INT32 counts\n", j + 1,
                    js.position[j]);
            return -1;
        }
        if (put_frame(s, &f, utime + FRAME_GAP_US * (j + 1)) < 0)
            return -1;
    }
    s->cycles++;
    return 0;
}

/* Waits up to timeout_ms for a signal. 1: a signal came (stop), 0: timeout, -1: error. */
static int wait_signal(sim *s, int timeout_ms, int extra_fd, int *extra_ready)
{
    struct pollfd p[2] = {{.fd = s->sigfd, .events = POLLIN}, {.fd = extra_fd, .events = POLLIN}};
    int r = poll(p, extra_fd >= 0 ? 2 : 1, timeout_ms);
    if (r < 0)
        return errno == EINTR ? 0 : -1;
    if (p[0].revents & POLLIN)
        return 1;
    if (extra_ready != NULL)
        *extra_ready = extra_fd >= 0 && (p[1].revents & (POLLIN | POLLHUP | POLLERR));
    return 0;
}

static int run_cycles(sim *s, double duration)
{
    long cycles = (long)floor(duration * s->o.rate + 1e-9);
    int paced = s->log == NULL && !s->o.fast;
    int64_t start = mono_us();
    for (long k = 0; k < cycles; k++) {
        double t = (double)k / s->o.rate;
        if (paced) {
            int64_t due = start + (int64_t)llround(t * 1e6);
            int64_t now = mono_us();
            int rc = wait_signal(s, due > now ? (int)((due - now + 999) / 1000) : 0, -1, NULL);
            if (rc != 0)
                return rc < 0 ? -1 : 0;
        } else if ((k & 1023) == 0 && wait_signal(s, 0, -1, NULL) != 0) {
            return 0;
        }
        int64_t utime = s->o.start_utime + (int64_t)llround(t * 1e6);
        if (put_cycle(s, t, utime, s->o.sync) < 0)
            return -1;
    }
    return 0;
}

static int run_answer_sync(sim *s, double duration)
{
    int64_t start = -1;
    for (;;) {
        int ready = 0;
        int rc = wait_signal(s, 100, s->fd, &ready);
        if (rc != 0)
            return rc < 0 ? -1 : 0;
        if (start >= 0 && mono_us() - start > (int64_t)(duration * 1e6))
            return 0;
        if (!ready)
            continue;
        struct can_frame f;
        ssize_t n = recv(s->fd, &f, sizeof f, MSG_DONTWAIT);
        if (n == 0) {
            fprintf(stderr, PROG ": the SYNC producer went away\n");
            return -1;
        }
        if (n != (ssize_t)sizeof f)
            continue;
        if ((f.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG)) ||
            (f.can_id & CAN_SFF_MASK) != CANOPEN_SYNC_COB)
            continue;
        int64_t now = mono_us();
        if (start < 0)
            start = now;
        double t = (double)(now - start) / 1e6;
        if (t > duration)
            return 0;
        if (put_cycle(s, t, 0, 0) < 0)
            return -1;
    }
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-sim-can " AXYB_VERSION_STRING "\n");
        return 0;
    }
    sim s;
    memset(&s, 0, sizeof s);
    s.fd = -1;
    if (options_parse(argc, argv, &s.o) < 0)
        return 2;
    char err[512];
    if (s.o.truth != NULL && simcell_load_truth(s.o.truth, &s.o.cell, err, sizeof err) < 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return 1;
    }
    if (simcell_create(&s.o.cell, &s.cell, err, sizeof err) < 0) {
        fprintf(stderr, PROG ": %s\n", err);
        return 1;
    }
    double tj[SAMPLE_MAX_JOINTS];
    simcell_joints_true(s.cell, 0, tj, &s.n);
    if (s.o.first_node + s.n - 1 > CANOPEN_NODE_MAX) {
        fprintf(stderr, PROG ": --first-node %d: %d joints need node ids up to %d (max %d)\n",
                s.o.first_node, s.n, s.o.first_node + s.n - 1, CANOPEN_NODE_MAX);
        simcell_destroy(s.cell);
        return 2;
    }
    for (int j = 0; j < s.n; j++)
        s.jm[j] = (canopen_joint_map){.node = s.o.first_node + j,
                                      .pdo = 1,
                                      .byte = 0,
                                      .scale = 2.0 * M_PI / s.o.counts_per_rev,
                                      .sign = 1,
                                      .offset_rad = 0};
    double duration = s.o.duration >= 0 ? s.o.duration : simcell_duration(s.cell);

    int rc = 1;
    switch (s.o.out) {
    case OUT_FD:
        if (canopen_socket_adopt(s.o.fd, err, sizeof err) < 0) {
            fprintf(stderr, PROG ": --fd: %s\n", err);
            goto out;
        }
        s.fd = s.o.fd;
        break;
    case OUT_CANDUMP:
        s.log = strcmp(s.o.path, "-") == 0 ? stdout : fopen(s.o.path, "w");
        if (s.log == NULL) {
            fprintf(stderr, PROG ": --candump %s: %s\n", s.o.path, strerror(errno));
            goto out;
        }
        break;
    case OUT_INTERFACE: {
        uint32_t sync_id = CANOPEN_SYNC_COB;
        int fd =
            canopen_socket_open(s.o.ifname, &sync_id, s.o.answer_sync ? 1 : 0, err, sizeof err);
        if (fd < 0) {
            fprintf(stderr, PROG ": %s\n", err);
            goto out;
        }
        s.fd = fd;
        break;
    }
    default:
        goto out;
    }

    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    s.sigfd = signalfd(-1, &mask, SFD_CLOEXEC);
    if (s.sigfd < 0) {
        fprintf(stderr, PROG ": signalfd: %s\n", strerror(errno));
        goto out;
    }
    rc = (s.o.answer_sync ? run_answer_sync(&s, duration) : run_cycles(&s, duration)) < 0 ? 1 : 0;
    if (s.log != NULL && fflush(s.log) != 0) {
        fprintf(stderr, PROG ": writing %s: %s\n", s.o.path, strerror(errno));
        rc = 1;
    }
    if (!s.o.quiet)
        fprintf(stderr, PROG ": %" PRIu64 " cycles, %" PRIu64 " frames, %d joints\n", s.cycles,
                s.frames, s.n);
    close(s.sigfd);
out:
    if (s.log != NULL && s.log != stdout && fclose(s.log) != 0 && rc == 0) {
        fprintf(stderr, PROG ": closing %s: %s\n", s.o.path, strerror(errno));
        rc = 1;
    }
    if (s.o.out == OUT_INTERFACE && s.fd >= 0)
        close(s.fd);
    simcell_destroy(s.cell);
    return rc;
}
