/* axyb-sim-ndi — an NDI Combined API tracker (Polaris-like, one tool on port handle 0A) on a
 * pseudo-terminal, reporting poses of the simulated cell (tools/sim/simcell.h).
 *
 * Stand-ins for what a pty cannot carry:
 *   break      a received NUL byte (what ndi_serial_break writes on a pty), or the text command
 *              RESET, resets the emulated device: 9600 baud, not initialised, reply RESETBE6F.
 *   baud rate  after answering COMM with OKAY (at the old rate) the device switches. Linux keeps
 *              the rate in the pty's termios and reports the slave's settings on the master, so
 *              for every later command the simulator compares cfgetospeed() of the pty with its
 *              own rate; on a mismatch (a host that did not retune) it answers with noise, as a
 *              real line at the wrong rate would, and ignores the command.
 *
 * Test hooks (counted over tracking replies, n = 1, 2, ...): --bad-crc-every N corrupts the CRC
 * of every Nth reply; --truncate-every N sends only the first half of every Nth reply (no CR /
 * no body CRC); --garbage-every N writes 7 noise bytes before every Nth reply. --unplug-after S
 * closes the pty S seconds after TSTART (SIGUSR1 does it at once), keeps it closed for
 * --unplug-for S, then opens a new one, repoints --link and prints "reopened PATH". At exit it
 * prints "replies N", the number of tracking replies sent. */
#include <errno.h>
#include <fcntl.h>
#include <getopt.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <termios.h>
#include <time.h>
#include <unistd.h>

#include "axyb/version.h"
#include "ndi_crc.h"
#include "ndi_parse.h"
#include "ndi_serial.h"
#include "simcell.h"

#define TOOL_HANDLE 0x0A
#define ERR_INVALID 0x01
#define ERR_BAD_CRC 0x04
#define ERR_PARAMS  0x07
#define ERR_PORT    0x08
#define ERR_MODE    0x0C

typedef struct options {
    const char *link;
    const char *truth;
    simcell_config cell;
    int mode; /* 0 any, 1 tx only, 2 bx only */
    double speed, frame_hz;
    int bad_crc_every, truncate_every, garbage_every;
    double unplug_after, unplug_for;
    int quiet;
} options;

typedef struct sim {
    const options *o;
    simcell *cell;
    int master, slave;
    char path[128];
    char cmd[512];
    size_t cmd_len;
    int baud; /* the emulated device's current rate */
    int initialised, tracking, port_init, port_enabled;
    uint64_t replies; /* tracking replies sent */
    int64_t start_ns, track_start_ns;
    int64_t cached_frame;
    tracker_sample cached;
    int unplugged_once;
} sim;

static int64_t mono_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static void usage(FILE *f)
{
    fprintf(f,
            "Usage: axyb-sim-ndi [OPTION]...\n"
            "Emulates an NDI Combined API tracker (one tool, port handle 0A) on a pseudo-terminal\n"
            "and prints the device path as its first line on stdout. Poses come from the same\n"
            "simulated cell as axyb-sim-cell (same --truth/--seed describe the same motion).\n"
            "\n"
            "  --link PATH         keep a symlink PATH -> the pty (repointed after a replug)\n");
    simcell_options_help(f, SIMCELL_OPT_TRUTH | SIMCELL_OPT_PLAN | SIMCELL_OPT_DROPOUT |
                                SIMCELL_OPT_BUMP);
    fprintf(f,
            "  --mode any|tx|bx    tracking replies supported; the other gets ERROR01 (any)\n"
            "  --speed F           simulated time runs F times faster than real time (1)\n"
            "  --frame-hz HZ       camera frame rate, the frame counter's rate (60)\n"
            "  --bad-crc-every N   corrupt the CRC of every Nth tracking reply\n"
            "  --truncate-every N  send only the first half of every Nth tracking reply\n"
            "  --garbage-every N   write 7 noise bytes before every Nth tracking reply\n"
            "  --unplug-after S    close the pty S s after TSTART (once; SIGUSR1: now)\n"
            "  --unplug-for S      how long it stays closed (1)\n"
            "  --quiet             no log lines on stderr\n"
            "  --help              this text\n"
            "  --version           the version\n"
            "\n"
            "Break stand-in: a NUL byte or the command RESET. The host's baud switch is checked\n"
            "through the pty's termios (a command at the wrong rate gets noise).\n"
            "At exit \"replies N\" (tracking replies sent) is printed on stdout.\n"
            "Exit status: 0 on SIGINT/SIGTERM, 1 on error, 2 on a usage error.\n");
}

static int num(const char *opt, const char *s, double lo, double hi, double *v)
{
    char err[160];
    if (simcell_parse_double(opt, s, lo, hi, v, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-ndi: %s\n", err);
        return -1;
    }
    return 0;
}

/* getopt value of every option simcell_option handles (outside the char range). */
#define OPT_CELL 256

static int parse_args(int argc, char **argv, options *o)
{
    static const struct option lo[] = {
        {"link", 1, 0, 'l'},          {"truth", 1, 0, OPT_CELL},    {"seed", 1, 0, OPT_CELL},
        {"mode", 1, 0, 'm'},          {"speed", 1, 0, 'S'},         {"frame-hz", 1, 0, 'f'},
        {"stations", 1, 0, OPT_CELL}, {"dwell", 1, 0, OPT_CELL},    {"move", 1, 0, OPT_CELL},
        {"dropout", 1, 0, OPT_CELL},  {"bad-crc-every", 1, 0, 'b'}, {"truncate-every", 1, 0, 'T'},
        {"garbage-every", 1, 0, 'g'}, {"unplug-after", 1, 0, 'u'},  {"unplug-for", 1, 0, 'U'},
        {"bump-at", 1, 0, OPT_CELL},  {"bump", 1, 0, OPT_CELL},     {"tool-bump", 1, 0, OPT_CELL},
        {"quiet", 0, 0, 'q'},         {"help", 0, 0, 'h'},          {0, 0, 0, 0}};
    int c;
    double v;
    int idx = 0;
    while ((c = getopt_long(argc, argv, "", lo, &idx)) != -1) {
        const char *name = lo[idx].name;
        switch (c) {
        case 'l':
            o->link = optarg;
            break;
        case OPT_CELL: {
            char err[160];
            if (simcell_option(name, optarg, &o->cell, &o->truth, err, sizeof err) != 1) {
                fprintf(stderr, "axyb-sim-ndi: %s\n", err);
                return -1;
            }
            break;
        }
        case 'm':
            if (strcmp(optarg, "any") == 0)
                o->mode = 0;
            else if (strcmp(optarg, "tx") == 0)
                o->mode = 1;
            else if (strcmp(optarg, "bx") == 0)
                o->mode = 2;
            else {
                fprintf(stderr, "axyb-sim-ndi: --mode: '%s' is not any, tx or bx\n", optarg);
                return -1;
            }
            break;
        case 'q':
            o->quiet = 1;
            break;
        case 'h':
            usage(stdout);
            exit(0);
        case '?':
            return -1;
        default:
            if (num(name, optarg, 0, 1e9, &v) != 0)
                return -1;
            if (c == 'S')
                o->speed = v;
            else if (c == 'f')
                o->frame_hz = v;
            else if (c == 'b')
                o->bad_crc_every = (int)v;
            else if (c == 'T')
                o->truncate_every = (int)v;
            else if (c == 'g')
                o->garbage_every = (int)v;
            else if (c == 'u')
                o->unplug_after = v;
            else if (c == 'U')
                o->unplug_for = v;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "axyb-sim-ndi: unexpected argument '%s'\n", argv[optind]);
        return -1;
    }
    if (o->speed <= 0 || o->frame_hz <= 0) {
        fprintf(stderr, "axyb-sim-ndi: --speed and --frame-hz must be positive\n");
        return -1;
    }
    return 0;
}

/* ---- the pty ---- */

static int pty_open(sim *s)
{
    struct termios t;
    memset(&t, 0, sizeof t);
    cfmakeraw(&t);
    t.c_cflag |= CLOCAL | CREAD | CS8;
    cfsetispeed(&t, B9600);
    cfsetospeed(&t, B9600);
    if (openpty(&s->master, &s->slave, s->path, &t, NULL) != 0) {
        fprintf(stderr, "axyb-sim-ndi: openpty: %s\n", strerror(errno));
        return -1;
    }
    /* The slave stays open here too, so the master never reads EIO while the host reconnects. */
    fcntl(s->master, F_SETFL, fcntl(s->master, F_GETFL) | O_NONBLOCK);
    fcntl(s->master, F_SETFD, FD_CLOEXEC);
    fcntl(s->slave, F_SETFD, FD_CLOEXEC);
    if (s->o->link) {
        char tmp[4096];
        snprintf(tmp, sizeof tmp, "%s.tmp%d", s->o->link, (int)getpid());
        unlink(tmp);
        if (symlink(s->path, tmp) != 0 || rename(tmp, s->o->link) != 0) {
            fprintf(stderr, "axyb-sim-ndi: symlink %s -> %s: %s\n", s->o->link, s->path,
                    strerror(errno));
            return -1;
        }
    }
    s->baud = 9600;
    s->initialised = s->tracking = s->port_init = s->port_enabled = 0;
    s->cmd_len = 0;
    return 0;
}

static void pty_close(sim *s)
{
    close(s->master);
    close(s->slave);
    s->master = s->slave = -1;
    if (s->o->link)
        unlink(s->o->link);
}

/* ---- replies ---- */

static void put(sim *s, const void *b, size_t n)
{
    const uint8_t *p = b;
    while (n > 0) {
        ssize_t w = write(s->master, p, n);
        if (w < 0) {
            if (errno == EAGAIN) {
                struct pollfd pf = {s->master, POLLOUT, 0};
                poll(&pf, 1, 100);
                continue;
            }
            return;
        }
        p += w;
        n -= (size_t)w;
    }
}

static void reply_text(sim *s, const char *body)
{
    uint8_t buf[2048];
    size_t n = ndi_format_text(body, buf, sizeof buf);
    put(s, buf, n);
}

static void reply_error(sim *s, int code)
{
    char b[16];
    snprintf(b, sizeof b, "ERROR%02X", code);
    reply_text(s, b);
}

static void do_reset(sim *s)
{
    s->baud = 9600;
    s->initialised = s->tracking = s->port_init = s->port_enabled = 0;
    reply_text(s, "RESET");
    if (!s->o->quiet)
        fprintf(stderr, "axyb-sim-ndi: break: reset\n");
}

/* The pose at the current camera frame (cached per frame, like a real tracker's latest frame). */
static void current_pose(sim *s, ndi_tracking *tr)
{
    int64_t now = mono_ns();
    int64_t frame = (int64_t)floor((double)(now - s->start_ns) * 1e-9 * s->o->frame_hz);
    if (frame != s->cached_frame) {
        double t = s->o->speed * (double)frame / s->o->frame_hz;
        double dur = simcell_duration(s->cell);
        t = fmod(t, dur); /* repeat the plan, as axyb-sim-cell does */
        simcell_tracker(s->cell, t, 0, &s->cached);
        simcell_announce_bump(s->cell, t, "axyb-sim-ndi", s->o->quiet ? NULL : stderr);
        s->cached_frame = frame;
    }
    memset(tr, 0, sizeof *tr);
    tr->n = 1;
    ndi_handle_data *h = &tr->h[0];
    h->handle = TOOL_HANDLE;
    h->frame = (uint32_t)frame;
    h->has_frame = 1;
    /* port status: occupied (0x01), initialised (0x10), enabled (0x20) */
    h->port_status = 0x31;
    if (s->cached.visible) {
        h->status = NDI_HANDLE_VALID;
        for (int j = 0; j < 4; j++)
            h->q[j] = s->cached.orientation[j];
        for (int j = 0; j < 3; j++)
            h->t[j] = s->cached.position[j];
        h->error = s->cached.error_rms;
    } else {
        h->status = NDI_HANDLE_MISSING;
        h->port_status |= 0x40; /* out of volume */
    }
}

static void noise(sim *s, size_t n)
{
    /* Control and high bytes: never part of a text reply, and no C4 A5 start sequence. */
    static const uint8_t pool[] = {0x01, 0x07, 0x13, 0x1B, 0x80, 0x9F, 0xE5, 0xFE, 0xFF, 0x00};
    uint8_t b[64];
    for (size_t i = 0; i < n && i < sizeof b; i++)
        b[i] = pool[(s->replies * 7 + i) % sizeof pool];
    put(s, b, n < sizeof b ? n : sizeof b);
}

static void reply_tracking(sim *s, int binary)
{
    ndi_tracking tr;
    current_pose(s, &tr);
    uint8_t buf[4096];
    size_t n;
    if (binary) {
        n = ndi_format_bx(&tr, buf, sizeof buf);
    } else {
        char body[2048];
        ndi_format_tx_body(&tr, body, sizeof body);
        n = ndi_format_text(body, buf, sizeof buf);
    }
    uint64_t k = ++s->replies;
    const options *o = s->o;
    if (o->garbage_every > 0 && k % (uint64_t)o->garbage_every == 0)
        noise(s, 7);
    if (o->truncate_every > 0 && k % (uint64_t)o->truncate_every == 0) {
        put(s, buf, n / 2);
        return;
    }
    if (o->bad_crc_every > 0 && k % (uint64_t)o->bad_crc_every == 0)
        buf[n - (binary ? 1 : 2)] ^= binary ? 0x5A : 0x01; /* a CRC byte / hex digit */
    put(s, buf, n);
}

static void command(sim *s, char *c, size_t n)
{
    /* NAME:ARGS + 4 hex CRC, or NAME ARGS without CRC. */
    char *colon = memchr(c, ':', n);
    char name[16] = "", args[256] = "";
    if (colon) {
        if (n < (size_t)(colon - c) + 1 + 4) {
            reply_error(s, ERR_BAD_CRC);
            return;
        }
        char crc_txt[5];
        memcpy(crc_txt, c + n - 4, 4);
        crc_txt[4] = 0;
        char *end;
        unsigned long want = strtoul(crc_txt, &end, 16);
        if (*end || ndi_crc16(c, n - 4) != want) {
            reply_error(s, ERR_BAD_CRC);
            return;
        }
        n -= 4;
        snprintf(name, sizeof name, "%.*s", (int)(colon - c), c);
        snprintf(args, sizeof args, "%.*s", (int)(n - (size_t)(colon - c) - 1), colon + 1);
    } else {
        char *sp = memchr(c, ' ', n);
        size_t nl = sp ? (size_t)(sp - c) : n;
        snprintf(name, sizeof name, "%.*s", (int)nl, c);
        if (sp)
            snprintf(args, sizeof args, "%.*s", (int)(n - nl - 1), sp + 1);
    }
    if (strcmp(name, "RESET") == 0) {
        do_reset(s);
        return;
    }
    /* A host that did not follow the baud switch is heard as noise, and answered likewise. */
    int host = ndi_serial_get_baud(s->master);
    if (host > 0 && host != s->baud) {
        if (!s->o->quiet)
            fprintf(stderr, "axyb-sim-ndi: host at %d baud, device at %d: '%s' garbled\n", host,
                    s->baud, name);
        noise(s, 5);
        return;
    }
    if (strcmp(name, "INIT") == 0) {
        s->initialised = 1;
        s->tracking = s->port_init = s->port_enabled = 0;
        reply_text(s, "OKAY");
    } else if (!s->initialised) {
        reply_error(s, ERR_MODE);
    } else if (strcmp(name, "COMM") == 0) {
        int b = strlen(args) == 5 ? ndi_baud_from_code(args[0] - '0') : -1;
        if (b < 0 || strcmp(args + 1, "0000") != 0) {
            reply_error(s, ERR_PARAMS);
            return;
        }
        reply_text(s, "OKAY"); /* at the old rate, then switch */
        s->baud = b;
        if (!s->o->quiet)
            fprintf(stderr, "axyb-sim-ndi: COMM: now %d baud\n", b);
    } else if (strcmp(name, "PHSR") == 0) {
        int which = atoi(args);
        int listed = (which == 0) || (which == 2 && !s->port_init) ||
                     (which == 3 && s->port_init && !s->port_enabled) ||
                     (which == 4 && s->port_enabled);
        char b[32];
        if (listed)
            snprintf(b, sizeof b, "01%02X%03X", TOOL_HANDLE, s->port_enabled ? 0x31 : 0x01);
        else
            snprintf(b, sizeof b, "00");
        reply_text(s, b);
    } else if (strcmp(name, "PINIT") == 0 || strcmp(name, "PENA") == 0) {
        char hh[3] = {args[0], args[0] ? args[1] : 0, 0};
        unsigned h = (unsigned)strtoul(hh, NULL, 16);
        if (strlen(args) < 2 || h != TOOL_HANDLE) {
            reply_error(s, ERR_PORT);
        } else if (name[1] == 'E' && !s->port_init) {
            reply_error(s, ERR_MODE);
        } else {
            if (name[1] == 'I')
                s->port_init = 1;
            else
                s->port_enabled = 1;
            reply_text(s, "OKAY");
        }
    } else if (strcmp(name, "TSTART") == 0) {
        s->tracking = 1;
        s->track_start_ns = mono_ns();
        reply_text(s, "OKAY");
        if (!s->o->quiet)
            fprintf(stderr, "axyb-sim-ndi: tracking at %d baud\n", s->baud);
    } else if (strcmp(name, "TSTOP") == 0) {
        s->tracking = 0;
        reply_text(s, "OKAY");
    } else if (strcmp(name, "TX") == 0 || strcmp(name, "BX") == 0) {
        int binary = name[0] == 'B';
        if ((s->o->mode == 1 && binary) || (s->o->mode == 2 && !binary))
            reply_error(s, ERR_INVALID);
        else if (!s->tracking)
            reply_error(s, ERR_MODE);
        else if (args[0] && strcmp(args, "0001") != 0)
            reply_error(s, ERR_PARAMS); /* only reply option 0001 is emulated */
        else
            reply_tracking(s, binary);
    } else {
        reply_error(s, ERR_INVALID);
    }
}

static int on_input(sim *s)
{
    uint8_t buf[1024];
    ssize_t r = read(s->master, buf, sizeof buf);
    if (r <= 0)
        return (r < 0 && errno == EAGAIN) ? 0 : -1;
    for (ssize_t i = 0; i < r; i++) {
        uint8_t b = buf[i];
        if (b == 0) {
            s->cmd_len = 0;
            do_reset(s);
        } else if (b == '\r') {
            s->cmd[s->cmd_len] = 0;
            if (s->cmd_len > 0)
                command(s, s->cmd, s->cmd_len);
            s->cmd_len = 0;
        } else if (s->cmd_len + 1 < sizeof s->cmd) {
            s->cmd[s->cmd_len++] = (char)b;
        } else {
            s->cmd_len = 0;
            reply_error(s, 0x02); /* command too long */
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-sim-ndi " AXYB_VERSION_STRING "\n");
        return 0;
    }
    options o = {.speed = 1, .frame_hz = 60, .unplug_for = 1};
    simcell_config_default(&o.cell);
    if (parse_args(argc, argv, &o) != 0) {
        fprintf(stderr, "Try 'axyb-sim-ndi --help'.\n");
        return 2;
    }
    char err[256];
    if (o.truth && simcell_load_truth(o.truth, &o.cell, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-ndi: %s\n", err);
        return 1;
    }
    sim s = {.o = &o, .master = -1, .slave = -1, .cached_frame = -1};
    if (simcell_create(&o.cell, &s.cell, err, sizeof err) != 0) {
        fprintf(stderr, "axyb-sim-ndi: %s\n", err);
        return 1;
    }
    sigset_t mask;
    sigemptyset(&mask);
    sigaddset(&mask, SIGINT);
    sigaddset(&mask, SIGTERM);
    sigaddset(&mask, SIGUSR1);
    sigprocmask(SIG_BLOCK, &mask, NULL);
    int sfd = signalfd(-1, &mask, SFD_CLOEXEC);
    signal(SIGPIPE, SIG_IGN);
    if (sfd < 0 || pty_open(&s) != 0)
        return 1;
    printf("%s\n", s.path);
    fflush(stdout);
    s.start_ns = mono_ns();
    int64_t replug_at = -1;
    int rc = 0;
    for (;;) {
        struct pollfd pf[2] = {{sfd, POLLIN, 0}, {s.master, POLLIN, 0}};
        int timeout = 100;
        int n = poll(pf, s.master >= 0 ? 2 : 1, timeout);
        if (n < 0 && errno != EINTR)
            break;
        int64_t now = mono_ns();
        int unplug = 0;
        if (pf[0].revents & POLLIN) {
            struct signalfd_siginfo si;
            if (read(sfd, &si, sizeof si) == (ssize_t)sizeof si) {
                if (si.ssi_signo == SIGUSR1)
                    unplug = s.master >= 0;
                else
                    break;
            }
        }
        if (s.master >= 0 && (pf[1].revents & POLLIN) && on_input(&s) != 0) {
            fprintf(stderr, "axyb-sim-ndi: pty read failed: %s\n", strerror(errno));
            rc = 1;
            break;
        }
        if (s.master >= 0 && o.unplug_after > 0 && !s.unplugged_once && s.tracking &&
            now - s.track_start_ns >= (int64_t)(o.unplug_after * 1e9))
            unplug = 1;
        if (unplug) {
            s.unplugged_once = 1;
            pty_close(&s);
            replug_at = now + (int64_t)(o.unplug_for * 1e9);
            if (!o.quiet)
                fprintf(stderr, "axyb-sim-ndi: unplugged for %g s\n", o.unplug_for);
        }
        if (s.master < 0 && replug_at >= 0 && now >= replug_at) {
            if (pty_open(&s) != 0) {
                rc = 1;
                break;
            }
            replug_at = -1;
            printf("reopened %s\n", s.path);
            fflush(stdout);
        }
    }
    if (s.master >= 0)
        pty_close(&s);
    /* For tests: how many tracking replies went out (damaged ones included). */
    printf("replies %" PRIu64 "\n", s.replies);
    fflush(stdout);
    simcell_destroy(s.cell);
    return rc;
}
