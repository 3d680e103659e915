/* axyb-solve: offline solver for A_i X = Y B_i. Reads a pose file, prints the calibration JSON.
 * All parsing and formatting lives in axyb_formats, all math in libaxyb; this file reads
 * files, maps options and statuses to the CLI's contract (exit codes, FILE:LINE messages). */
#include <errno.h>
#include <getopt.h>
#include <stdarg.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/axyb.h"
#include "axyb/formats.h"
#include "escape.h"
#include "model_args.h"
#include "solve_kinematics.h"
#include "solve_streams.h"

enum {
    EXIT_OK = 0,
    EXIT_FAIL = 1,       /* other failures: no convergence, out of memory, write error */
    EXIT_INPUT = 2,      /* unreadable or malformed input */
    EXIT_DEGENERATE = 3, /* the data cannot determine X and Y */
    EXIT_USAGE = 64      /* EX_USAGE */
};

static const char help_text[] =
    "Usage: axyb-solve [OPTIONS] FILE\n"
    "Solve A_i X = Y B_i for the tool and base transforms of a robot cell (Zhuang, Roth,\n"
    "Sudhakar 1994) from pose pairs, and print the calibration as JSON on stdout.\n"
    "FILE is a pose file; '-' reads standard input.\n"
    "\n"
    "Frames (T_a_b maps frame-b coordinates into frame a; both sides of A X = Y B are\n"
    "T_world_flange):\n"
    "  A_i = T_world_tool   pose of the tool (tracker target) in the world (tracker) frame,\n"
    "                       measured by the tracker\n"
    "  B_i = T_base_flange  pose of the flange in the robot base frame, from forward kinematics\n"
    "  X   = T_tool_flange = TOOL^-1   output keys \"X\", and \"tool_in_flange\" (= X^-1 = TOOL)\n"
    "  Y   = T_world_base  = BASE      output keys \"Y\", and \"base_in_world\"  (= Y = BASE)\n"
    "\n"
    "Options:\n"
    "  --method M        auto (default), ml, zhuang, shah or li. zhuang is the paper's linear\n"
    "                    method (quaternions, eqs. 22-24 and 32); shah (Kronecker product,\n"
    "                    2013) and li (dual quaternion / Kronecker, 2010) are linear too.\n"
    "                    ml starts from the best linear estimate (by residual) and refines X\n"
    "                    and Y jointly by maximum likelihood, with covariance and standard\n"
    "                    deviations; a refinement that does not converge is an error (exit 1).\n"
    "                    auto is ml, but falls back to the best linear estimate instead.\n"
    "                    ml and auto set outlier pairs aside; the linear methods cannot, so a\n"
    "                    linear answer with |TOOL|, |BASE| or rms_position over 1000 times the\n"
    "                    data's length scale (the median translation length of A or of B) is\n"
    "                    refused: exit 2, FILE:LINE of the pair with the largest translation;\n"
    "                    so is one whose rms_position reaches that scale (FILE:LINE of the\n"
    "                    pair with the largest residual).\n"
    "  Robot model, for q1..qN columns (ignored, with a note, for b_ columns):\n" MODEL_ARGS_HELP
    "  --kinematics      with --model and q1..qN columns: calibrate the robot's geometry\n"
    "                    too (DH theta/d/a/alpha, Hayati's beta for parallel axes, or a\n"
    "                    general chain's joint origins), beside BASE and TOOL. A may be 6-D\n"
    "                    (a_tx..a_qz) or positions only (a_tx,a_ty,a_tz: TOOL is a point).\n"
    "                    The output adds \"kinematics\": every parameter with nominal,\n"
    "                    estimate, std, status identified|fixed and the reason a fixed one is\n"
    "                    not identifiable, observability, condition and the 5-fold\n"
    "                    cross-validated error {position, orientation_deg} against held-out\n"
    "                    measurements (their noise included). --sigma-*, --robust, --tol apply;\n"
    "                    --method does not (the start is always auto): giving it is an error.\n"
    "  --write-model OUT with --kinematics: also write the calibrated model to OUT, an INI\n"
    "                    model (OUT.ini, a DH model; beta_rad keys for Hayati's tilts) or a\n"
    "                    URDF (OUT.urdf: --model's URDF with the chain's joint origins and the\n"
    "                    tip adjusted), written to OUT.tmp and renamed, after the JSON.\n"
    "  --streams TRACKER with --model: calibration from continuous motion. TRACKER is a\n"
    "                    CSV of timestamped tracker samples (utime,a_tx,a_ty,a_tz,a_qw,a_qx,\n"
    "                    a_qy,a_qz; optional visible 0|1, sigma_pos, sigma_rot_rad|deg), FILE a\n"
    "                    CSV of timestamped joint samples (utime,q1..qN), utime in integer\n"
    "                    microseconds on each stream's own clock. A stream sampled at a fixed\n"
    "                    period has its stamps replaced by its fitted clock's (removing the\n"
    "                    host's jitter; a stream that is not periodic keeps them; stderr says\n"
    "                    which). Estimates the time offset\n"
    "                    (cross-correlation of angular speeds, then jointly with X and Y by\n"
    "                    maximum likelihood, joints interpolated piecewise-cubically), forms\n"
    "                    pairs away from dropouts, gaps and high accelerations every 20 ms, and\n"
    "                    solves; the output adds \"time_offset\": {\"tracker_late_ms\",\n"
    "                    \"std_ms\"} (positive: the tracker's timestamps are later than the\n"
    "                    joints' for the same instant). axyb-log2csv makes both files from\n"
    "                    an axyb-record log.\n"
    "  --max-offset-ms D with --streams: the offset's search range +-D ms (default 100)\n"
    "  --pair-spacing-ms auto|MS\n"
    "                    with --streams: least time between two pairs. auto (default): the\n"
    "                    least stride at which the residuals are nearly uncorrelated (every\n"
    "                    sample for white tracker noise); 0: every tracker sample\n"
    "  --sigma-rot DEG   ml/auto: known rotation noise (1 sigma, degrees) of A; default:\n"
    "                    estimated from the data. Per-pair sigma_rot_* columns override it.\n"
    "  --sigma-pos LEN   ml/auto: known position noise (1 sigma, length unit of the file) of\n"
    "                    A; default: estimated. Per-pair sigma_pos columns override it.\n"
    "  --robust on|off   ml/auto: robust loss and gross-outlier rejection (default on)\n"
    "  --max-pairs N     refuse a pose file of more than N pairs (default 1000000); a line\n"
    "                    may be at most 1 MiB (CSV and model files), the whole file 2 KiB per\n"
    "                    allowed pair; beyond a cap: exit 2, FILE:LINE, having read no more\n"
    "  --tol TOL         validation tolerance for |q| - 1 and for orthonormality of rotation\n"
    "                    matrices, max |R^T R - I| and |det R - 1| (default 1e-6). Quaternions\n"
    "                    within it are normalised; rotations are never silently repaired.\n"
    "  -h, --help        this text\n"
    "      --version     the version\n"
    "\n"
    "Pose file, CSV: a plain comma-separated file, no quoting (no field needs it). Lines\n"
    "whose first non-blank character is '#' are comments; blank lines are skipped. The first\n"
    "other line is the header; columns are found by name, in any order:\n"
    "  a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz   A: translation and unit quaternion (w,x,y,z)\n"
    "  b_tx,b_ty,b_tz,b_qw,b_qx,b_qy,b_qz   B, the same\n"
    "  or q1..qN instead of the b_ columns: joint values (rad for revolute joints, length\n"
    "    for prismatic ones), N = the model's joint count; then B = FK(q) with --model\n"
    "  sigma_pos, sigma_rot_rad or sigma_rot_deg (optional): that pair's noise of A\n"
    "    (e.g. the tracker's own error estimate); 0 = the global value\n"
    "  Any other column name is an error. Every row has exactly the header's fields, each\n"
    "  a finite decimal number.\n"
    "Pose file, JSON (first non-blank character '['): a list of [A, B] pairs, each matrix a\n"
    "  4x4 row-major nested array:  [ [ [[r00,r01,r02,tx],[...],[...],[0,0,0,1]], B ], ... ]\n"
    "  Rotation blocks must be orthonormal with det +1 within --tol.\n"
    "Lengths may be in any unit (the paper uses mm); the output keeps it. Angles are radians\n"
    "in every input file.\n"
    "\n"
    "Model file (INI):\n"
    "  [robot]    name = NAME   convention = standard|modified   joints = N (optional)\n"
    "             length_unit = mm|m (optional, default mm: the unit of d, a and prismatic\n"
    "             limits, scaled to --length-unit)\n"
    "  [jointK]   K = 1..N (N <= 16, no gaps): type = revolute|prismatic (default revolute),\n"
    "             theta_rad (or theta_deg), d, a, alpha_rad (or alpha_deg) - all four required;\n"
    "             optional: beta_rad (or beta_deg, Hayati's tilt about y, default 0), limits\n"
    "             min_deg/max_deg or min_rad/max_rad (prismatic: min/max, a length), name.\n"
    "  Standard DH: Rz(theta) Tz(d) Tx(a) Rx(alpha) Ry(beta); modified (Craig): Rx(alpha)\n"
    "  Tx(a) Ry(beta) Rz(theta) Tz(d). theta (revolute) or d (prismatic) is the offset added\n"
    "  to q. Comments: lines starting with ';' or '#', or ' ; comment' after a value. Keys\n"
    "  are not indented. Example: tools/solve/models/puma560.ini (the built-in puma560).\n"
    "Model file (URDF, lengths in metres): the chain from --base-link to --tip-link;\n"
    "  revolute, continuous and prismatic joints are q1..qN in chain order, fixed joints are\n"
    "  folded in; floating, planar and mimic joints in the chain are errors.\n"
    "\n"
    "Output JSON: method, pairs, X, Y (4x4 row-major), tool_in_flange and base_in_world\n"
    "  (each: matrix, quaternion [w,x,y,z], translation, and std {rotation_deg, translation}\n"
    "  when a covariance is known), residuals {rms_position, rms_rotation_deg, per_pair\n"
    "  [{index, line, position, rotation_deg, outlier, reason}]}, diagnostics (uniqueness\n"
    "  conditions of the paper's Thms 3.1-3.3, singular values, condition numbers); refined\n"
    "  results add iterations, noise {sigma_rot_deg, sigma_pos}, std {tool_in_flange,\n"
    "  base_in_world}, covariance (12x12) and covariance_convention. Residuals compare each\n"
    "  measured A_i with Y B_i X^-1 in the tracker frame. Angles in the output are degrees\n"
    "  and their keys end in _deg; the covariance is in radians (see covariance_convention).\n"
    "\n"
    "Exit status:\n"
    "  0   success; the calibration JSON is on stdout\n"
    "  1   other failure (e.g. refinement did not converge); stdout has\n"
    "      {\"status\", \"error\", \"pairs\"}, stderr the reason\n"
    "  2   unreadable or malformed input; stderr says FILE:LINE: what is wrong; stdout empty\n"
    "  3   degenerate data: the poses cannot determine X and Y; stderr names the condition,\n"
    "      stdout has {\"status\": \"degenerate\", \"error\", \"pairs\", \"diagnostics\"}\n"
    "  64  usage error\n"
    "\n"
    "Examples (tools/solve/examples/, made by make-examples.py):\n"
    "  axyb-solve --method zhuang puma-exact.csv\n"
    "  axyb-solve puma-noisy.csv\n"
    "  axyb-solve --model puma560 puma-joints.csv\n"
    "  axyb-solve --model puma560 --kinematics --write-model puma-cal.ini puma-kinematic.csv\n"
    "  axyb-solve --method li puma-exact.json\n"
    "  axyb-solve --model ur5e --streams streams-tracker.csv streams-joints.csv\n";

__attribute__((format(printf, 1, 2))) static int usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("axyb-solve: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs(" (see axyb-solve --help)\n", stderr);
    return EXIT_USAGE;
}

/* Input caps (issue 10 item 6): a line of a pose or model file is at most SOLVE_MAX_LINE bytes,
 * a pose file holds at most --max-pairs pairs (CSV rows after the header, JSON [A, B] elements)
 * and at most SOLVE_PAIR_BYTES per allowed pair in all (blank lines and comments included), so
 * memory stays within a small multiple of what the allowed pairs need, whatever the input. */
#define SOLVE_MAX_LINE          ((size_t)1 << 20)
#define SOLVE_PAIR_BYTES        ((size_t)2048)
#define SOLVE_DEFAULT_MAX_PAIRS ((size_t)1000000)

/* What the reader has seen so far, fed chunk by chunk. */
typedef struct solve_scan {
    size_t max_pairs, max_bytes;
    int line;                     /* 1-based line of the next byte */
    size_t line_len;              /* bytes of the current line so far */
    int mode;                     /* 0 undecided, 1 CSV, 2 JSON */
    int first;                    /* first non-blank byte of the current line, 0 if none yet */
    int csv_header;               /* CSV: the header line has been seen */
    size_t records;               /* CSV rows or JSON pairs */
    int depth, in_string, escape; /* JSON */
    char why[160];                /* set when a cap is exceeded */
} solve_scan;

__attribute__((format(printf, 2, 3))) static int solve_scan_fail(solve_scan *sc, const char *fmt,
                                                                 ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(sc->why, sizeof sc->why, fmt, ap);
    va_end(ap);
    return -1;
}

/* Scans n bytes; returns -1 (sc->why, sc->line set) when a cap is exceeded. */
static int solve_scan_feed(solve_scan *sc, const char *b, size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        const unsigned char c = (unsigned char)b[i];
        if (c == '\n') {
            if (sc->mode == 1 && sc->first != 0 && sc->first != '#') {
                if (!sc->csv_header)
                    sc->csv_header = 1;
                else if (++sc->records > sc->max_pairs)
                    return solve_scan_fail(sc, "more than %zu pose pairs (--max-pairs)",
                                           sc->max_pairs);
            }
            ++sc->line;
            sc->line_len = 0;
            sc->first = 0;
            continue;
        }
        /* The line cap is for line-oriented files; a JSON file may be one long line, and its
         * pair count and the byte budget bound it. */
        if (++sc->line_len > SOLVE_MAX_LINE && sc->mode != 2)
            return solve_scan_fail(sc, "line longer than %zu bytes (the cap of a line)",
                                   SOLVE_MAX_LINE);
        /* A UTF-8 byte-order mark (the first 3 bytes of the file) is not content. */
        const int bom = sc->line == 1 && sc->line_len <= 3 && c >= 0x80;
        const int blank = c == ' ' || c == '\t' || c == '\r' || bom;
        if (sc->first == 0 && !blank) {
            sc->first = c;
            /* The poses parser's test: JSON when the first non-blank byte is '['. */
            if (sc->mode == 0)
                sc->mode = c == '[' ? 2 : 1;
        }
        if (sc->mode != 2)
            continue;
        if (sc->in_string) {
            if (sc->escape)
                sc->escape = 0;
            else if (c == '\\')
                sc->escape = 1;
            else if (c == '"')
                sc->in_string = 0;
        } else if (c == '"') {
            sc->in_string = 1;
        } else if (c == '[' || c == '{') {
            if (++sc->depth == 2 && ++sc->records > sc->max_pairs)
                return solve_scan_fail(sc, "more than %zu pose pairs (--max-pairs)", sc->max_pairs);
        } else if (c == ']' || c == '}') {
            --sc->depth;
        }
    }
    return 0;
}

/* Reads a whole file ("-" = stdin) into a malloc'd buffer, in chunks, checking the caps as it
 * goes (max_pairs 0: not a pose file but a model file, read as lines within 16 MiB). Returns 0,
 * an errno value, or -1 when a cap is exceeded (then *line and why say where and which). */
static int solve_read_file(const char *path, size_t max_pairs, char **out, size_t *len, int *line,
                           char *why, size_t why_len)
{
    FILE *f = strcmp(path, "-") == 0 ? stdin : fopen(path, "rb");
    if (f == NULL)
        return errno;
    solve_scan sc;
    memset(&sc, 0, sizeof sc);
    sc.max_pairs = max_pairs > 0 ? max_pairs : SIZE_MAX;
    sc.max_bytes = max_pairs == 0 ? (size_t)16 << 20
                   : max_pairs < (SIZE_MAX - SOLVE_MAX_LINE) / SOLVE_PAIR_BYTES
                       ? max_pairs * SOLVE_PAIR_BYTES + SOLVE_MAX_LINE
                       : SIZE_MAX;
    sc.mode = max_pairs == 0 ? 1 : 0;
    sc.line = 1;
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    int rc = 0;
    while (buf != NULL) {
        if (n == cap) {
            char *nb = realloc(buf, cap * 2);
            if (nb == NULL) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
        size_t got = fread(buf + n, 1, cap - n, f);
        /* The scanner sees only the bytes within the budget, so when the budget is crossed
         * sc.line is the line of the first byte beyond it (not the end of this chunk). */
        const int over = got > sc.max_bytes - n;
        if (solve_scan_feed(&sc, buf + n, over ? sc.max_bytes - n : got) != 0) {
            rc = -1;
            break;
        }
        n += got;
        if (over) {
            solve_scan_fail(&sc,
                            max_pairs == 0 ? "input longer than %zu bytes"
                                           : "input longer than %zu bytes (2 KiB per pair of "
                                             "--max-pairs)",
                            sc.max_bytes);
            rc = -1;
            break;
        }
        if (got == 0) {
            if (ferror(f))
                rc = errno ? errno : EIO;
            break;
        }
    }
    /* A last CSV row without a newline counts too. */
    if (rc == 0 && buf != NULL && solve_scan_feed(&sc, "\n", 1) != 0)
        rc = -1;
    if (buf == NULL)
        rc = ENOMEM;
    if (f != stdin)
        fclose(f);
    if (rc != 0) {
        if (rc == -1) {
            *line = sc.line;
            snprintf(why, why_len, "%s", sc.why);
        }
        free(buf);
        return rc;
    }
    *out = buf;
    *len = n;
    return 0;
}

/* Input text on stderr goes through escape_fputs (tools/common/escape.h; issue 10 item 9). */
static void put_escaped(const char *s)
{
    escape_fputs(s, stderr);
}

static void print_located(const char *name, const axyb_error *e)
{
    put_escaped(name);
    if (e->line > 0)
        fprintf(stderr, ":%d", e->line);
    fputs(": ", stderr);
    put_escaped(e->message);
    fputc('\n', stderr);
}

/* Parses a finite number option; returns 0 on success. */
static int solve_number(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

typedef struct solve_args {
    const char *file;
    const char *model;
    int kinematics;
    int method_given;        /* --method was given */
    const char *write_model; /* --write-model OUT, or NULL */
    model_args margs;        /* --model and its options */
    axyb_options opt;
    size_t max_pairs;
    const char *streams;    /* --streams TRACKER: FILE is then the joints CSV */
    double pair_spacing_ms; /* --pair-spacing-ms (AXYB_STREAM_SPACING_AUTO by default) */
    double max_offset_ms;   /* --max-offset-ms */
} solve_args;

/* Returns -1 to go on, else the exit status. */
static int solve_parse_args(int argc, char **argv, solve_args *a)
{
    static const struct option longopts[] = {{"method", required_argument, NULL, 'm'},
                                             MODEL_ARGS_LONGOPTS,
                                             {"kinematics", no_argument, NULL, 'K'},
                                             {"write-model", required_argument, NULL, 'W'},
                                             {"sigma-rot", required_argument, NULL, 'r'},
                                             {"sigma-pos", required_argument, NULL, 'p'},
                                             {"robust", required_argument, NULL, 'R'},
                                             {"tol", required_argument, NULL, 't'},
                                             {"max-pairs", required_argument, NULL, 'P'},
                                             {"streams", required_argument, NULL, 'S'},
                                             {"max-offset-ms", required_argument, NULL, 'O'},
                                             {"pair-spacing-ms", required_argument, NULL, 'G'},
                                             {"help", no_argument, NULL, 'h'},
                                             {NULL, 0, NULL, 0}};
    axyb_options_default(&a->opt);
    a->opt.method = AXYB_METHOD_AUTO;
    a->model = NULL;
    a->kinematics = 0;
    a->method_given = 0;
    a->write_model = NULL;
    model_args_init(&a->margs);
    a->file = NULL;
    a->max_pairs = SOLVE_DEFAULT_MAX_PAIRS;
    a->streams = NULL;
    a->pair_spacing_ms = AXYB_STREAM_SPACING_AUTO;
    a->max_offset_ms = 100.0;
    int c;
    double v;
    opterr = 0;
    while ((c = getopt_long(argc, argv, ":h", longopts, NULL)) != -1) {
        switch (c) {
        case 'm': {
            axyb_error e;
            if (axyb_method_from_name(optarg, &a->opt.method, &e) != AXYB_OK)
                return usage_error("--method '%s': expected auto, ml, zhuang, shah or li", optarg);
            a->method_given = 1;
            break;
        }
        case 'K':
            a->kinematics = 1;
            break;
        case 'W': {
            size_t n = strlen(optarg);
            if (!((n > 4 && strcmp(optarg + n - 4, ".ini") == 0) ||
                  (n > 5 && strcmp(optarg + n - 5, ".urdf") == 0)))
                return usage_error("--write-model '%s': the file must end in .ini or .urdf",
                                   optarg);
            a->write_model = optarg;
            break;
        }
        case 'r':
            if (solve_number(optarg, &v) != 0 || v < 0)
                return usage_error("--sigma-rot '%s': expected degrees >= 0", optarg);
            a->opt.sigma_rot = v * (M_PI / 180.0);
            break;
        case 'p':
            if (solve_number(optarg, &v) != 0 || v < 0)
                return usage_error("--sigma-pos '%s': expected a length >= 0", optarg);
            a->opt.sigma_pos = v;
            break;
        case 'R':
            if (strcmp(optarg, "on") == 0)
                a->opt.robust = 1;
            else if (strcmp(optarg, "off") == 0)
                a->opt.robust = 0;
            else
                return usage_error("--robust '%s': expected on or off", optarg);
            break;
        case 't':
            if (solve_number(optarg, &v) != 0 || !(v > 0))
                return usage_error("--tol '%s': expected a positive number", optarg);
            a->opt.tol = v;
            break;
        case 'P': {
            char *end = NULL;
            errno = 0;
            unsigned long long n = strtoull(optarg, &end, 10);
            if (end == optarg || *end != '\0' || errno == ERANGE || n == 0 || optarg[0] == '-' ||
                n > (unsigned long long)INT32_MAX)
                return usage_error("--max-pairs '%s': expected a count from 1 to 2147483647",
                                   optarg);
            a->max_pairs = (size_t)n;
            break;
        }
        case 'S':
            a->streams = optarg;
            break;
        case 'O':
            if (solve_number(optarg, &v) != 0 || !(v > 0))
                return usage_error("--max-offset-ms '%s': expected milliseconds > 0", optarg);
            a->max_offset_ms = v;
            break;
        case 'G':
            if (strcmp(optarg, "auto") == 0)
                v = AXYB_STREAM_SPACING_AUTO;
            else if (solve_number(optarg, &v) != 0 || !(v >= 0 && v <= 10000))
                return usage_error("--pair-spacing-ms '%s': expected auto or 0-10000 ms", optarg);
            a->pair_spacing_ms = v;
            break;
        case 'h':
            fputs(help_text, stdout);
            return EXIT_OK;
        case ':':
            return usage_error("%s needs an argument", argv[optind - 1]);
        default: {
            int r = model_args_option(&a->margs, c, optarg, "axyb-solve");
            if (r < 0)
                return EXIT_USAGE;
            if (r == 0)
                return usage_error("unknown option '%s'", argv[optind - 1]);
            a->model = a->margs.model;
            break;
        }
        }
    }
    if (a->kinematics && a->model == NULL)
        return usage_error("%s needs --model", "--kinematics");
    if (a->streams != NULL && a->model == NULL)
        return usage_error("%s needs --model", "--streams");
    if (a->streams != NULL && a->kinematics)
        return usage_error("%s", "--streams and --kinematics do not go together");
    /* The kinematic calibration always starts from auto (axyb_kinematics_solve): a --method
     * would be silently ignored, so it is refused. */
    if (a->method_given && a->kinematics)
        return usage_error("%s", "--method and --kinematics do not go together (the kinematic "
                                 "calibration always starts from auto)");
    if (a->write_model != NULL && !a->kinematics)
        return usage_error("%s needs --kinematics", "--write-model");
    if (optind != argc - 1)
        return usage_error("%s", a->streams != NULL ? "--streams TRACKER needs one JOINTS file"
                                 : optind >= argc   ? "expected one FILE"
                                                    : "expected only one FILE");
    a->file = argv[optind];
    return -1;
}

/* Resolves --model and its options (tools/common): a built-in name first, else a model file
 * (INI or URDF). Returns -1 or an exit status. */
static int solve_load_model(const solve_args *a, axyb_robot_model *model)
{
    int rc = model_args_load(&a->margs, "axyb-solve", model);
    return rc == 0 ? -1 : rc == 2 ? EXIT_INPUT : EXIT_FAIL;
}

static int solve_print(const char *json)
{
    if (json == NULL) {
        fputs("axyb-solve: out of memory formatting the JSON\n", stderr);
        return EXIT_FAIL;
    }
    if (fputs(json, stdout) < 0 || fputc('\n', stdout) < 0 || fflush(stdout) != 0) {
        fprintf(stderr, "axyb-solve: writing stdout: %s\n", strerror(errno));
        return EXIT_FAIL;
    }
    return EXIT_OK;
}

/* --streams: FILE (the joints) is read, the tracker file next, within the same caps. */
static int solve_run_streams(const solve_args *a, const axyb_robot_model *model, const char *jname,
                             char *jtext, size_t jlen)
{
    const char *tname = strcmp(a->streams, "-") == 0 ? "<stdin>" : a->streams;
    char *ttext = NULL, why[160];
    size_t tlen = 0;
    int line = 0;
    int rc = solve_read_file(a->streams, a->max_pairs, &ttext, &tlen, &line, why, sizeof why);
    if (rc != 0) {
        put_escaped(tname);
        if (rc == -1)
            fprintf(stderr, ":%d: %s\n", line, why);
        else
            fprintf(stderr, ": cannot read: %s\n", strerror(rc));
        free(jtext);
        return EXIT_INPUT;
    }
    rc = solve_streams(tname, ttext, tlen, jname, jtext, jlen, model, &a->opt, a->max_offset_ms,
                       a->pair_spacing_ms);
    free(ttext);
    free(jtext);
    return rc;
}

static int solve_run(const solve_args *a)
{
    const char *name = strcmp(a->file, "-") == 0 ? "<stdin>" : a->file;
    axyb_robot_model model;
    if (a->model != NULL) {
        int rc = solve_load_model(a, &model);
        if (rc >= 0)
            return rc;
    }
    char *text = NULL, why[160];
    size_t len = 0;
    int line = 0;
    int rc = solve_read_file(a->file, a->max_pairs, &text, &len, &line, why, sizeof why);
    if (rc == -1) {
        put_escaped(name);
        fprintf(stderr, ":%d: %s\n", line, why);
        return EXIT_INPUT;
    }
    if (rc != 0) {
        put_escaped(name);
        fprintf(stderr, ": cannot read: %s\n", strerror(rc));
        return EXIT_INPUT;
    }
    if (a->streams != NULL)
        return solve_run_streams(a, &model, name, text, len);
    axyb_pose_set set;
    axyb_error err;
    axyb_status st = axyb_poses_parse_flags(text, len, a->model ? &model : NULL, a->opt.tol,
                                            a->kinematics ? AXYB_POSES_POSITIONS : 0u, &set, &err);
    free(text);
    if (st != AXYB_OK) {
        print_located(name, &err);
        return st == AXYB_ENOMEM ? EXIT_FAIL : EXIT_INPUT;
    }
    if (a->kinematics) {
        axyb_robot_model calibrated;
        rc = solve_kinematics(name, &model, &set, &a->opt, &calibrated);
        axyb_pose_set_free(&set);
        if (rc == EXIT_OK && a->write_model != NULL) {
            int w = model_args_write_model(&a->margs, &calibrated, a->write_model, "axyb-solve");
            if (w != 0)
                rc = w == 2 ? EXIT_INPUT : EXIT_FAIL;
        }
        return rc;
    }
    if (a->model != NULL && !set.from_joints) {
        put_escaped(name);
        fputs(": note: --model ignored, B comes from the file's b_ columns\n", stderr);
    }

    axyb_residual *res = calloc(set.count, sizeof *res);
    if (res == NULL) {
        axyb_pose_set_free(&set);
        fputs("axyb-solve: out of memory\n", stderr);
        return EXIT_FAIL;
    }
    axyb_result result;
    memset(&result, 0, sizeof result);
    st = axyb_solve(set.pairs, set.count, &a->opt, &result, res, &err);
    int exit_code;
    if (st == AXYB_OK) {
        char *json = axyb_calibration_json_lines(&result, res, set.count, set.lines);
        exit_code = solve_print(json);
        free(json);
    } else if (st == AXYB_EINPUT && err.index >= 0 && (size_t)err.index < set.count) {
        /* The solver's own validation names a pair: point at its line. */
        err.line = set.lines[err.index];
        print_located(name, &err);
        exit_code = EXIT_INPUT;
    } else {
        int degenerate = st == AXYB_EDEGENERATE;
        put_escaped(name);
        fputs(degenerate ? ": degenerate data: " : ": ", stderr);
        put_escaped(err.message);
        fputc('\n', stderr);
        char *json =
            axyb_failure_json(st, err.message, set.count, degenerate ? &result.diag : NULL);
        exit_code = solve_print(json);
        free(json);
        if (exit_code == EXIT_OK)
            exit_code = degenerate ? EXIT_DEGENERATE : EXIT_FAIL;
    }
    free(res);
    axyb_pose_set_free(&set);
    return exit_code;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-solve " AXYB_VERSION_STRING "\n");
        return 0;
    }
    solve_args args;
    int rc = solve_parse_args(argc, argv, &args);
    if (rc >= 0)
        return rc;
    return solve_run(&args);
}
