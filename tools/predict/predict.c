/* axyb-predict: where the tool is for given joint values. For each row of a CSV file of joint
 * values q1..qN prints T_world_tool = BASE FK(q) TOOL (BASE = base_in_world, TOOL =
 * tool_in_flange from a calibration JSON), or FK(q) = T_base_flange alone without one. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/axyb.h"
#include "axyb/formats.h"
#include "axyb/kinematics_json.h"
#include "axyb/version.h"
#include "escape.h"
#include "model_args.h"

/* The largest joint-value file read (bounded memory on /dev/zero or an endless pipe). */
#define PREDICT_MAX_FILE (1u << 30)

enum {
    EXIT_OK = 0,
    EXIT_FAIL = 1,  /* out of memory, write error */
    EXIT_INPUT = 2, /* unreadable or malformed input */
    EXIT_USAGE = 64
};

static const char help_text[] =
    "Usage: axyb-predict --model MODEL [--calibration CAL.json] [OPTIONS] FILE\n"
    "Prints, for each row of FILE, the tool pose T_world_tool = BASE FK(q) TOOL predicted\n"
    "from the joint values q1..qN, as CSV on stdout: the header tx,ty,tz,qw,qx,qy,qz and then\n"
    "one row per input row, in order (translation in the data's length unit, unit quaternion\n"
    "w,x,y,z with w >= 0). FILE '-' reads standard input.\n"
    "\n"
    "Options:\n" MODEL_ARGS_HELP "  --calibration CAL.json\n"
    "                    BASE (base_in_world) and TOOL (tool_in_flange) from what axyb-solve\n"
    "                    prints or the daemon's calibration.json. Without it the output is\n"
    "                    FK(q) alone, T_base_flange. A kinematic calibration (axyb-solve\n"
    "                    --kinematics, axybd with [solve] kinematics) carries the robot's\n"
    "                    calibrated geometry: MODEL is then either the nominal model it was\n"
    "                    calibrated from (the geometry is applied to it, noted on stderr) or\n"
    "                    the calibrated model written with it (--write-model, model.ini,\n"
    "                    model.urdf); another model is an error (exit 2).\n"
    "  -h, --help        this text\n"
    "      --version     the version\n"
    "\n"
    "FILE: CSV, no quoting; lines whose first non-blank character is '#' and blank lines are\n"
    "skipped. The first other line is the header; it must name q1..qN (N = the model's joint\n"
    "count: rad for revolute joints, length for prismatic ones) and may have other columns\n"
    "(e.g. the a_* columns of an axyb-solve pose file), which are ignored. Every row has the\n"
    "header's field count; the q fields are finite decimal numbers. A joint value outside the\n"
    "model's limits is computed and noted on stderr as FILE:LINE.\n"
    "\n"
    "Exit status: 0 success; 1 out of memory or write error; 2 unreadable or malformed input\n"
    "(stderr says FILE:LINE: what is wrong, stdout is empty); 64 usage error.\n"
    "\n"
    "Example:\n"
    "  axyb-predict --model puma560 --calibration tools/solve/examples/puma-truth.json \\\n"
    "      tools/solve/examples/puma-joints.csv\n";

__attribute__((format(printf, 1, 2))) static int usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("axyb-predict: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs(" (see axyb-predict --help)\n", stderr);
    return EXIT_USAGE;
}

typedef struct predict_args {
    model_args margs;
    const char *calibration;
    const char *file;
} predict_args;

/* Returns -1 to go on, else the exit status. */
static int predict_parse_args(int argc, char **argv, predict_args *a)
{
    static const struct option longopts[] = {MODEL_ARGS_LONGOPTS,
                                             {"calibration", required_argument, NULL, 'c'},
                                             {"help", no_argument, NULL, 'h'},
                                             {NULL, 0, NULL, 0}};
    model_args_init(&a->margs);
    a->calibration = NULL;
    a->file = NULL;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":h", longopts, NULL)) != -1) {
        switch (c) {
        case 'c':
            a->calibration = optarg;
            break;
        case 'h':
            fputs(help_text, stdout);
            return EXIT_OK;
        case ':':
            return usage_error("%s needs an argument", argv[optind - 1]);
        default: {
            int r = model_args_option(&a->margs, c, optarg, "axyb-predict");
            if (r < 0)
                return EXIT_USAGE;
            if (r == 0)
                return usage_error("unknown option '%s'", argv[optind - 1]);
        }
        }
    }
    if (a->margs.model == NULL)
        return usage_error("%s", "--model is required");
    if (optind != argc - 1)
        return usage_error("%s", optind >= argc ? "expected one FILE" : "expected only one FILE");
    a->file = argv[optind];
    return -1;
}

/* One CSV field [s, s + n) as a finite double; NULL or what is wrong. */
static const char *field_number(const char *s, size_t n, double *out)
{
    while (n > 0 && (*s == ' ' || *s == '\t'))
        s++, n--;
    while (n > 0 && (s[n - 1] == ' ' || s[n - 1] == '\t' || s[n - 1] == '\r'))
        n--;
    if (n == 0)
        return "is empty";
    char buf[64];
    if (n >= sizeof buf)
        return "is too long";
    memcpy(buf, s, n);
    buf[n] = '\0';
    for (size_t i = 0; i < n; i++)
        if (strchr("0123456789+-.eE", buf[i]) == NULL)
            return "is not a decimal number";
    char *end = NULL;
    errno = 0;
    double v = strtod(buf, &end);
    if (end != buf + n)
        return "is not a decimal number";
    if (errno == ERANGE && fabs(v) > 1.0)
        return "is out of range";
    if (!isfinite(v))
        return "is not finite";
    *out = v;
    return NULL;
}

typedef struct rows {
    double *q; /* count x n */
    int *line;
    size_t count, cap;
} rows;

/* The header: column index of each q1..qN in col[0..n-1]. */
static int parse_header(const char *name, int line, const char *s, size_t len, int n, int *col,
                        int *fields)
{
    for (int j = 0; j < n; j++)
        col[j] = -1;
    int k = 0;
    for (const char *p = s; p <= s + len; k++) {
        const char *e = memchr(p, ',', (size_t)(s + len - p));
        if (e == NULL)
            e = s + len;
        const char *f = p;
        size_t fl = (size_t)(e - p);
        while (fl > 0 && (*f == ' ' || *f == '\t'))
            f++, fl--;
        while (fl > 0 && (f[fl - 1] == ' ' || f[fl - 1] == '\t' || f[fl - 1] == '\r'))
            fl--;
        if (fl >= 2 && fl <= 4 && f[0] == 'q' && f[1] >= '1' && f[1] <= '9') {
            char *end = NULL;
            char buf[4];
            memcpy(buf, f + 1, fl - 1);
            buf[fl - 1] = '\0';
            long j = strtol(buf, &end, 10);
            if (*end == '\0') {
                if (j > n) {
                    escape_printf(stderr, "%s:%d: column q%ld but the model has %d joints\n", name,
                                  line, j, n);
                    return -1;
                }
                if (col[j - 1] >= 0) {
                    escape_printf(stderr, "%s:%d: column q%ld given twice\n", name, line, j);
                    return -1;
                }
                col[j - 1] = k;
            }
        }
        p = e + 1;
    }
    for (int j = 0; j < n; j++)
        if (col[j] < 0) {
            escape_printf(stderr, "%s:%d: the header has no column q%d (the model has %d joints)\n",
                          name, line, j + 1, n);
            return -1;
        }
    *fields = k;
    return 0;
}

/* Reads the joint rows of text; 0 or an exit status (message printed). */
static int parse_rows(const char *name, const char *text, size_t len, int n, rows *out)
{
    int col[AXYB_MAX_JOINTS], fields = 0, have_header = 0, line = 0;
    const size_t bom = len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0; /* as pose files */
    for (const char *p = text + bom; p < text + len;) {
        const char *nl = memchr(p, '\n', (size_t)(text + len - p));
        const char *end = nl ? nl : text + len;
        line++;
        const char *s = p;
        size_t sl = (size_t)(end - p);
        p = nl ? nl + 1 : text + len;
        while (sl > 0 && (*s == ' ' || *s == '\t'))
            s++, sl--;
        while (sl > 0 && (s[sl - 1] == '\r' || s[sl - 1] == ' ' || s[sl - 1] == '\t'))
            sl--;
        if (sl == 0 || s[0] == '#')
            continue;
        if (memchr(s, '\0', sl) != NULL) {
            escape_printf(stderr, "%s:%d: NUL byte in the line: not a text file\n", name, line);
            return EXIT_INPUT;
        }
        if (!have_header) {
            if (parse_header(name, line, s, sl, n, col, &fields) != 0)
                return EXIT_INPUT;
            have_header = 1;
            continue;
        }
        if (out->count == out->cap) {
            size_t cap = out->cap ? out->cap * 2 : 256;
            double *q = realloc(out->q, cap * (size_t)n * sizeof *q);
            if (q != NULL)
                out->q = q;
            int *l = realloc(out->line, cap * sizeof *l);
            if (l != NULL)
                out->line = l;
            if (q == NULL || l == NULL) {
                fputs("axyb-predict: out of memory\n", stderr);
                return EXIT_FAIL;
            }
            out->cap = cap;
        }
        double *q = out->q + out->count * (size_t)n;
        int k = 0;
        for (const char *f = s; f <= s + sl; k++) {
            const char *e = memchr(f, ',', (size_t)(s + sl - f));
            if (e == NULL)
                e = s + sl;
            for (int j = 0; j < n; j++)
                if (col[j] == k) {
                    const char *why = field_number(f, (size_t)(e - f), &q[j]);
                    if (why != NULL) {
                        escape_printf(stderr, "%s:%d: q%d '%.*s' %s\n", name, line, j + 1,
                                      (int)((e - f) < 40 ? (e - f) : 40), f, why);
                        return EXIT_INPUT;
                    }
                }
            f = e + 1;
        }
        if (k != fields) {
            escape_printf(stderr, "%s:%d: %d fields, the header has %d\n", name, line, k, fields);
            return EXIT_INPUT;
        }
        out->line[out->count++] = line;
    }
    if (!have_header) {
        escape_printf(stderr, "%s: no header line (q1..q%d)\n", name, n);
        return EXIT_INPUT;
    }
    return 0;
}

static int predict_run(const predict_args *a)
{
    axyb_robot_model model;
    int rc = model_args_load(&a->margs, "axyb-predict", &model);
    if (rc != 0)
        return rc == 2 ? EXIT_INPUT : EXIT_FAIL;
    axyb_transform base, tool;
    axyb_transform_identity(&base);
    axyb_transform_identity(&tool);
    char *text = NULL;
    size_t len = 0;
    axyb_error err;
    if (a->calibration != NULL) {
        rc = model_args_read_file(a->calibration, MODEL_ARGS_MAX_FILE, &text, &len);
        if (rc != 0) {
            escape_printf(stderr, "%s: cannot read: %s\n", a->calibration, strerror(rc));
            return EXIT_INPUT;
        }
        axyb_status st = axyb_calibration_parse(text, len, &tool, &base, &err);
        /* A kinematic calibration's BASE and TOOL hold only with its calibrated geometry. */
        int applied = 0;
        if (st == AXYB_OK)
            st = axyb_kinematics_json_model(text, len, &model, &model, &applied, &err);
        free(text);
        if (st == AXYB_OK && applied)
            escape_printf(stderr,
                          "axyb-predict: note: %s is a kinematic calibration: its robot "
                          "geometry applied to %s\n",
                          a->calibration, a->margs.model);
        if (st != AXYB_OK) {
            if (err.line > 0)
                escape_printf(stderr, "%s:%d: %s\n", a->calibration, err.line, err.message);
            else
                escape_printf(stderr, "%s: %s\n", a->calibration, err.message);
            return st == AXYB_ENOMEM ? EXIT_FAIL : EXIT_INPUT;
        }
    }
    const char *name = strcmp(a->file, "-") == 0 ? "<stdin>" : a->file;
    rc = model_args_read_file(a->file, PREDICT_MAX_FILE, &text, &len);
    if (rc != 0) {
        escape_printf(stderr, "%s: cannot read: %s\n", name, strerror(rc));
        return EXIT_INPUT;
    }
    rows r = {NULL, NULL, 0, 0};
    const int n = model.joints;
    rc = parse_rows(name, text, len, n, &r);
    free(text);
    /* Every row is computed before anything is printed: on exit 2 stdout stays empty. */
    double(*out)[7] = rc == 0 && r.count > 0 ? malloc(r.count * sizeof *out) : NULL;
    if (rc == 0 && r.count > 0 && out == NULL) {
        fputs("axyb-predict: out of memory\n", stderr);
        rc = EXIT_FAIL;
    }
    for (size_t i = 0; rc == 0 && i < r.count; i++) {
        const double *q = r.q + i * (size_t)n;
        for (int j = 0; j < n; j++) {
            const axyb_dh_link *l = &model.link[j];
            if (l->has_limits && (q[j] < l->q_min || q[j] > l->q_max))
                escape_printf(stderr,
                              "%s:%d: note: q%d = %.17g is outside the model's limits [%g, %g]\n",
                              name, r.line[i], j + 1, q[j], l->q_min, l->q_max);
        }
        axyb_transform B, t, T;
        if (axyb_fk(&model, q, (size_t)n, &B, &err) != AXYB_OK) {
            escape_printf(stderr, "%s:%d: %s\n", name, r.line[i], err.message);
            rc = EXIT_INPUT;
            break;
        }
        axyb_transform_compose(&base, &B, &t);
        axyb_transform_compose(&t, &tool, &T);
        axyb_quat qt;
        axyb_quat_from_matrix(T.R, &qt);
        if (qt.w < 0) {
            qt.w = -qt.w;
            qt.x = -qt.x;
            qt.y = -qt.y;
            qt.z = -qt.z;
        }
        const double v[7] = {T.t[0], T.t[1], T.t[2], qt.w, qt.x, qt.y, qt.z};
        memcpy(out[i], v, sizeof v);
    }
    if (rc == 0) {
        printf("tx,ty,tz,qw,qx,qy,qz\n");
        for (size_t i = 0; i < r.count; i++)
            printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", out[i][0], out[i][1], out[i][2],
                   out[i][3], out[i][4], out[i][5], out[i][6]);
        if (fflush(stdout) != 0 || ferror(stdout)) {
            fprintf(stderr, "axyb-predict: writing stdout: %s\n", strerror(errno));
            rc = EXIT_FAIL;
        }
    }
    free(out);
    free(r.q);
    free(r.line);
    return rc;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-predict " AXYB_VERSION_STRING "\n");
        return 0;
    }
    predict_args args;
    int rc = predict_parse_args(argc, argv, &args);
    if (rc >= 0)
        return rc;
    return predict_run(&args);
}
