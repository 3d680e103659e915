/* axyb-plan: which joint configurations to calibrate at (issue 12). Selects N of a candidate
 * pool (the user's reachable configurations, or samples within the joint limits) that maximise
 * the information about BASE and TOOL (axyb_plan_select, plan.h), prints them in a visiting
 * order, and the predicted tool-point error after them on stderr. */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/axyb.h"
#include "axyb/formats.h"
#include "axyb/plan.h"
#include "axyb/version.h"
#include "escape.h"
#include "model_args.h"

/* The largest candidate file read (bounded memory on /dev/zero or an endless pipe). */
#define PLAN_MAX_FILE    (1u << 28)
#define PLAN_MAX_SAMPLES 1000000u

enum {
    EXIT_OK = 0,
    EXIT_FAIL = 1,  /* out of memory, write error */
    EXIT_INPUT = 2, /* unreadable or malformed input */
    EXIT_DEGENERATE = 3,
    EXIT_USAGE = 64
};

enum {
    OPT_CANDIDATES = 1,
    OPT_LIMITS,
    OPT_COUNT,
    OPT_KINEMATICS,
    OPT_CRITERION,
    OPT_SEED,
    OPT_SIGMA_ROT,
    OPT_SIGMA_POS,
    OPT_TRUTH,
    OPT_SAMPLES
};

static const char help_text[] =
    "Usage: axyb-plan --model MODEL [--candidates FILE.csv] [OPTIONS]\n"
    "Selects --count joint configurations of a candidate pool at which a calibration learns\n"
    "most about BASE and TOOL (with --kinematics also about the robot model's identifiable\n"
    "parameters): optimal design on the Fisher information of axyb-solve's maximum-likelihood\n"
    "problem, greedy selection then exchange. Prints them as CSV on stdout: the header\n"
    "q1,...,qN and one row per configuration, in a visiting order that keeps joint motion\n"
    "short (candidate rows are copied as written, at full precision). On stderr: the predicted\n"
    "1-sigma tool-point position error (root-sum-square over x, y, z) over the workspace (the\n"
    "candidate pool) after those configurations, maximum and RMS.\n"
    "\n"
    "Options:\n" MODEL_ARGS_HELP
    "  --candidates FILE the pool: CSV whose header names q1..qN (rad for revolute joints,\n"
    "                    length for prismatic; other columns are ignored), one reachable\n"
    "                    configuration per row; '#' lines and blank lines are skipped. Without\n"
    "                    it the pool is --samples configurations drawn uniformly within the\n"
    "                    joint limits (the model's, or --limits').\n"
    "  --limits FILE     joint limits overriding the model's, for the sampled pool: lines\n"
    "                    'qJ,MIN,MAX' (degrees for revolute joints, the length unit for\n"
    "                    prismatic ones); '#' lines and blank lines are skipped; joints not\n"
    "                    listed keep the model's limits.\n"
    "  --samples M       size of the sampled pool (default 2000)\n"
    "  --count N         configurations to select (default 12; at least 3)\n"
    "  --kinematics      also plan for the kinematic parameters axyb-solve --kinematics\n"
    "                    identifies from the pool (--count at least as many residuals, 6 per\n"
    "                    configuration, as its parameters: 7 for a 6-joint DH robot)\n"
    "  --criterion d|i   d: D-optimal, maximise the information's determinant (default);\n"
    "                    i: I-optimal, minimise the mean predicted tool-point variance over\n"
    "                    the pool (what a user sees; the better choice with --kinematics)\n"
    "  --seed S          seed of the sampled pool (default 1)\n"
    "  --sigma-rot DEG   rotation noise (1 sigma) of the tracker's poses (default 0.00577,\n"
    "                    Table II level 1: 0.01 deg / sqrt 3)\n"
    "  --sigma-pos LEN   position noise (1 sigma, length unit; default 0.1 mm / sqrt 3)\n"
    "  --truth CAL.json  the BASE and TOOL the information is computed at (axyb-solve output,\n"
    "                    calibration.json). The information depends on them; without it\n"
    "                    BASE = identity and TOOL = a 100 mm offset along the flange's z axis\n"
    "                    (a rough guess costs little: see bench/plan).\n"
    "  -h, --help        this text\n"
    "      --version     the version\n"
    "\n"
    "Exit status: 0 success; 1 out of memory or write error; 2 unreadable or malformed input\n"
    "(stderr says FILE:LINE: what is wrong, stdout is empty); 3 degenerate pool (all rotations\n"
    "about one axis, fewer than 3 distinct candidates, --count too small: stderr names it);\n"
    "64 usage error.\n"
    "\n"
    "Example:\n"
    "  axyb-plan --model ur5e --count 12 > poses.csv\n";

__attribute__((format(printf, 1, 2))) static int usage_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("axyb-plan: ", stderr);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputs(" (see axyb-plan --help)\n", stderr);
    return EXIT_USAGE;
}

typedef struct plan_args {
    model_args margs;
    const char *candidates, *limits, *truth;
    long count, samples;
    int kinematics;
    axyb_plan_criterion criterion;
    uint64_t seed;
    double sigma_rot_deg, sigma_pos; /* 0 = default */
} plan_args;

/* A finite number from a whole option argument; -1 if it is not one. */
static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_long(const char *s, long lo, long hi, long *out)
{
    char *end = NULL;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || v < lo || v > hi)
        return -1;
    *out = v;
    return 0;
}

/* Returns -1 to go on, else the exit status. */
static int plan_parse_args(int argc, char **argv, plan_args *a)
{
    static const struct option longopts[] = {
        MODEL_ARGS_LONGOPTS,
        {"candidates", required_argument, NULL, OPT_CANDIDATES},
        {"limits", required_argument, NULL, OPT_LIMITS},
        {"count", required_argument, NULL, OPT_COUNT},
        {"samples", required_argument, NULL, OPT_SAMPLES},
        {"kinematics", no_argument, NULL, OPT_KINEMATICS},
        {"criterion", required_argument, NULL, OPT_CRITERION},
        {"seed", required_argument, NULL, OPT_SEED},
        {"sigma-rot", required_argument, NULL, OPT_SIGMA_ROT},
        {"sigma-pos", required_argument, NULL, OPT_SIGMA_POS},
        {"truth", required_argument, NULL, OPT_TRUTH},
        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    memset(a, 0, sizeof *a);
    model_args_init(&a->margs);
    a->count = 12;
    a->samples = 2000;
    a->seed = 1;
    a->criterion = AXYB_PLAN_D_OPTIMAL;
    opterr = 0;
    int c;
    while ((c = getopt_long(argc, argv, ":h", longopts, NULL)) != -1) {
        switch (c) {
        case OPT_CANDIDATES:
            a->candidates = optarg;
            break;
        case OPT_LIMITS:
            a->limits = optarg;
            break;
        case OPT_TRUTH:
            a->truth = optarg;
            break;
        case OPT_COUNT:
            if (parse_long(optarg, 1, 100000, &a->count) != 0)
                return usage_error("--count '%s': expected an integer 1..100000", optarg);
            break;
        case OPT_SAMPLES:
            if (parse_long(optarg, 1, PLAN_MAX_SAMPLES, &a->samples) != 0)
                return usage_error("--samples '%s': expected an integer 1..%u", optarg,
                                   PLAN_MAX_SAMPLES);
            break;
        case OPT_KINEMATICS:
            a->kinematics = 1;
            break;
        case OPT_CRITERION:
            if (strcmp(optarg, "d") == 0)
                a->criterion = AXYB_PLAN_D_OPTIMAL;
            else if (strcmp(optarg, "i") == 0)
                a->criterion = AXYB_PLAN_I_OPTIMAL;
            else
                return usage_error("--criterion '%s': expected d or i", optarg);
            break;
        case OPT_SEED: {
            char *end = NULL;
            errno = 0;
            unsigned long long v = strtoull(optarg, &end, 10);
            if (end == optarg || *end != '\0' || errno == ERANGE || optarg[0] == '-')
                return usage_error("--seed '%s': expected a non-negative integer", optarg);
            a->seed = (uint64_t)v;
            break;
        }
        case OPT_SIGMA_ROT:
            if (parse_double(optarg, &a->sigma_rot_deg) != 0 || !(a->sigma_rot_deg > 0))
                return usage_error("--sigma-rot '%s': expected a number > 0 (degrees)", optarg);
            break;
        case OPT_SIGMA_POS:
            if (parse_double(optarg, &a->sigma_pos) != 0 || !(a->sigma_pos > 0))
                return usage_error("--sigma-pos '%s': expected a number > 0 (length unit)", optarg);
            break;
        case 'h':
            fputs(help_text, stdout);
            return EXIT_OK;
        case ':':
            return usage_error("%s needs an argument", argv[optind - 1]);
        default: {
            int r = model_args_option(&a->margs, c, optarg, "axyb-plan");
            if (r < 0)
                return EXIT_USAGE;
            if (r == 0)
                return usage_error("unknown option '%s'", argv[optind - 1]);
        }
        }
    }
    if (a->margs.model == NULL)
        return usage_error("%s", "--model is required");
    if (optind != argc)
        return usage_error("unexpected argument '%s'", argv[optind]);
    if (a->candidates != NULL && a->limits != NULL)
        return usage_error("%s", "--limits is for the sampled pool; not with --candidates");
    return -1;
}

/* Trims blanks (and a CR) around [*s, *s + *n). */
static void trim(const char **s, size_t *n)
{
    while (*n > 0 && (**s == ' ' || **s == '\t'))
        (*s)++, (*n)--;
    while (*n > 0 && ((*s)[*n - 1] == ' ' || (*s)[*n - 1] == '\t' || (*s)[*n - 1] == '\r'))
        (*n)--;
}

/* One CSV field as a finite double; NULL or what is wrong. */
static const char *field_number(const char *s, size_t n, double *out)
{
    trim(&s, &n);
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

/* A joint column name qJ (J = 1..99) in [s, s + n): J, else 0. */
static int joint_column(const char *s, size_t n)
{
    trim(&s, &n);
    if (n < 2 || n > 3 || s[0] != 'q' || s[1] < '1' || s[1] > '9')
        return 0;
    if (n == 3 && (s[2] < '0' || s[2] > '9'))
        return 0;
    return n == 2 ? s[1] - '0' : (s[1] - '0') * 10 + (s[2] - '0');
}

/* The pool: values and, for rows read from a file, the q fields' text and line. */
typedef struct pool {
    double *q;   /* count x n */
    char **text; /* count entries, or NULL when sampled: "v1,...,vN" as written */
    int *line;
    size_t count, cap;
} pool;

static void pool_free(pool *p)
{
    if (p->text != NULL)
        for (size_t i = 0; i < p->count; i++)
            free(p->text[i]);
    free(p->text);
    free(p->q);
    free(p->line);
}

static int pool_grow(pool *p, int n)
{
    if (p->count < p->cap)
        return 0;
    size_t cap = p->cap ? p->cap * 2 : 256;
    double *q = realloc(p->q, cap * (size_t)n * sizeof *q);
    if (q != NULL)
        p->q = q;
    char **t = realloc(p->text, cap * sizeof *t);
    if (t != NULL)
        p->text = t;
    int *l = realloc(p->line, cap * sizeof *l);
    if (l != NULL)
        p->line = l;
    if (q == NULL || t == NULL || l == NULL)
        return -1;
    p->cap = cap;
    return 0;
}

/* Reads the candidate rows; 0 or an exit status (message printed). */
static int parse_candidates(const char *name, const char *text, size_t len, int n, pool *out)
{
    int col[AXYB_MAX_JOINTS], fields = 0, have_header = 0, line = 0;
    const size_t bom = len >= 3 && memcmp(text, "\xEF\xBB\xBF", 3) == 0 ? 3 : 0;
    for (const char *p = text + bom; p < text + len;) {
        const char *nl = memchr(p, '\n', (size_t)(text + len - p));
        const char *end = nl ? nl : text + len;
        line++;
        const char *s = p;
        size_t sl = (size_t)(end - p);
        p = nl ? nl + 1 : text + len;
        trim(&s, &sl);
        if (sl == 0 || s[0] == '#')
            continue;
        if (memchr(s, '\0', sl) != NULL) {
            escape_printf(stderr, "%s:%d: NUL byte in the line: not a text file\n", name, line);
            return EXIT_INPUT;
        }
        if (!have_header) {
            for (int j = 0; j < n; j++)
                col[j] = -1;
            int k = 0;
            for (const char *f = s; f <= s + sl; k++) {
                const char *e = memchr(f, ',', (size_t)(s + sl - f));
                if (e == NULL)
                    e = s + sl;
                const int j = joint_column(f, (size_t)(e - f));
                if (j > n) {
                    escape_printf(stderr, "%s:%d: column q%d but the model has %d joints\n", name,
                                  line, j, n);
                    return EXIT_INPUT;
                }
                if (j > 0 && col[j - 1] >= 0) {
                    escape_printf(stderr, "%s:%d: column q%d given twice\n", name, line, j);
                    return EXIT_INPUT;
                }
                if (j > 0)
                    col[j - 1] = k;
                f = e + 1;
            }
            for (int j = 0; j < n; j++)
                if (col[j] < 0) {
                    escape_printf(stderr,
                                  "%s:%d: the header has no column q%d (the model has %d "
                                  "joints)\n",
                                  name, line, j + 1, n);
                    return EXIT_INPUT;
                }
            fields = k;
            have_header = 1;
            continue;
        }
        if (pool_grow(out, n) != 0) {
            fputs("axyb-plan: out of memory\n", stderr);
            return EXIT_FAIL;
        }
        double *q = out->q + out->count * (size_t)n;
        const char *ft[AXYB_MAX_JOINTS];
        size_t fl[AXYB_MAX_JOINTS];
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
                    ft[j] = f;
                    fl[j] = (size_t)(e - f);
                    trim(&ft[j], &fl[j]);
                }
            f = e + 1;
        }
        if (k != fields) {
            escape_printf(stderr, "%s:%d: %d fields, the header has %d\n", name, line, k, fields);
            return EXIT_INPUT;
        }
        size_t tl = 0;
        for (int j = 0; j < n; j++)
            tl += fl[j] + 1;
        char *t = malloc(tl);
        if (t == NULL) {
            fputs("axyb-plan: out of memory\n", stderr);
            return EXIT_FAIL;
        }
        size_t o = 0;
        for (int j = 0; j < n; j++) {
            memcpy(t + o, ft[j], fl[j]);
            o += fl[j];
            t[o++] = j + 1 < n ? ',' : '\0';
        }
        out->text[out->count] = t;
        out->line[out->count++] = line;
    }
    if (!have_header) {
        escape_printf(stderr, "%s: no header line (q1..q%d)\n", name, n);
        return EXIT_INPUT;
    }
    return 0;
}

/* --limits: lines qJ,MIN,MAX (degrees for revolute joints); 0 or an exit status. */
static int parse_limits(const char *name, const char *text, size_t len, axyb_robot_model *m)
{
    int line = 0;
    for (const char *p = text; p < text + len;) {
        const char *nl = memchr(p, '\n', (size_t)(text + len - p));
        const char *end = nl ? nl : text + len;
        line++;
        const char *s = p;
        size_t sl = (size_t)(end - p);
        p = nl ? nl + 1 : text + len;
        trim(&s, &sl);
        if (sl == 0 || s[0] == '#')
            continue;
        if (memchr(s, '\0', sl) != NULL) {
            escape_printf(stderr, "%s:%d: NUL byte in the line: not a text file\n", name, line);
            return EXIT_INPUT;
        }
        const char *c1 = memchr(s, ',', sl);
        const char *c2 = c1 ? memchr(c1 + 1, ',', (size_t)(s + sl - c1 - 1)) : NULL;
        if (c2 == NULL || memchr(c2 + 1, ',', (size_t)(s + sl - c2 - 1)) != NULL) {
            escape_printf(stderr, "%s:%d: expected 'qJ,MIN,MAX'\n", name, line);
            return EXIT_INPUT;
        }
        const int j = joint_column(s, (size_t)(c1 - s));
        if (j == 0 || j > m->joints) {
            escape_printf(stderr, "%s:%d: '%.*s' is not a joint q1..q%d of the model\n", name, line,
                          (int)((c1 - s) < 40 ? (c1 - s) : 40), s, m->joints);
            return EXIT_INPUT;
        }
        double lo, hi;
        const char *why = field_number(c1 + 1, (size_t)(c2 - c1 - 1), &lo);
        if (why == NULL)
            why = field_number(c2 + 1, (size_t)(s + sl - c2 - 1), &hi);
        if (why != NULL) {
            escape_printf(stderr, "%s:%d: q%d: a limit %s\n", name, line, j, why);
            return EXIT_INPUT;
        }
        if (!(lo <= hi)) {
            escape_printf(stderr, "%s:%d: q%d: MIN %g is above MAX %g\n", name, line, j, lo, hi);
            return EXIT_INPUT;
        }
        axyb_dh_link *l = &m->link[j - 1];
        const double k = l->type == AXYB_JOINT_REVOLUTE ? M_PI / 180.0 : 1.0;
        l->has_limits = 1;
        l->q_min = lo * k;
        l->q_max = hi * k;
    }
    return 0;
}

static int read_text(const char *path, size_t max, char **text, size_t *len, const char **name)
{
    *name = strcmp(path, "-") == 0 ? "<stdin>" : path;
    int rc = model_args_read_file(path, max, text, len);
    if (rc != 0) {
        escape_printf(stderr, "%s: cannot read: %s\n", *name, strerror(rc));
        return EXIT_INPUT;
    }
    return 0;
}

static int plan_run(const plan_args *a)
{
    axyb_robot_model model;
    int rc = model_args_load(&a->margs, "axyb-plan", &model);
    if (rc != 0)
        return rc == 2 ? EXIT_INPUT : EXIT_FAIL;
    const double unit_mm = 1e-3 / a->margs.opt.length_unit; /* one mm in the length unit */
    axyb_transform base, tool;
    axyb_transform_identity(&base);
    axyb_transform_identity(&tool);
    tool.t[2] = 100.0 * unit_mm;
    char *text = NULL;
    size_t len = 0;
    const char *name = NULL;
    axyb_error err;
    if (a->truth != NULL) {
        if ((rc = read_text(a->truth, MODEL_ARGS_MAX_FILE, &text, &len, &name)) != 0)
            return rc;
        axyb_status st = axyb_calibration_parse(text, len, &tool, &base, &err);
        free(text);
        if (st != AXYB_OK) {
            if (err.line > 0)
                escape_printf(stderr, "%s:%d: %s\n", name, err.line, err.message);
            else
                escape_printf(stderr, "%s: %s\n", name, err.message);
            return st == AXYB_ENOMEM ? EXIT_FAIL : EXIT_INPUT;
        }
    }
    const int n = model.joints;
    pool p;
    memset(&p, 0, sizeof p);
    if (a->candidates != NULL) {
        if ((rc = read_text(a->candidates, PLAN_MAX_FILE, &text, &len, &name)) != 0)
            return rc;
        rc = parse_candidates(name, text, len, n, &p);
        free(text);
        if (rc != 0) {
            pool_free(&p);
            return rc;
        }
        for (size_t i = 0; i < p.count; i++)
            for (int j = 0; j < n; j++) {
                const axyb_dh_link *l = &model.link[j];
                const double v = p.q[i * (size_t)n + (size_t)j];
                if (l->has_limits && (v < l->q_min || v > l->q_max))
                    escape_printf(stderr,
                                  "%s:%d: note: q%d = %.17g is outside the model's limits [%g, "
                                  "%g]\n",
                                  name, p.line[i], j + 1, v, l->q_min, l->q_max);
            }
    } else {
        if (a->limits != NULL) {
            if ((rc = read_text(a->limits, MODEL_ARGS_MAX_FILE, &text, &len, &name)) != 0)
                return rc;
            rc = parse_limits(name, text, len, &model);
            free(text);
            if (rc != 0)
                return rc;
        }
        p.count = (size_t)a->samples;
        p.q = malloc(p.count * (size_t)n * sizeof *p.q);
        if (p.q == NULL) {
            fputs("axyb-plan: out of memory\n", stderr);
            return EXIT_FAIL;
        }
        if (axyb_plan_sample(&model, a->seed, p.count, p.q, &err) != AXYB_OK) {
            escape_printf(stderr, "axyb-plan: %s%s\n", err.message,
                          a->limits ? "" : " (give --candidates or --limits)");
            pool_free(&p);
            return EXIT_INPUT;
        }
    }
    axyb_plan_options o;
    axyb_plan_options_default(&o);
    o.criterion = a->criterion;
    o.kinematics = a->kinematics;
    o.seed = a->seed;
    if (a->sigma_rot_deg > 0)
        o.sigma_rot = a->sigma_rot_deg * M_PI / 180.0;
    o.sigma_pos = a->sigma_pos > 0 ? a->sigma_pos : o.sigma_pos * unit_mm;
    size_t *chosen = malloc((size_t)a->count * sizeof *chosen);
    if (chosen == NULL) {
        fputs("axyb-plan: out of memory\n", stderr);
        pool_free(&p);
        return EXIT_FAIL;
    }
    double smax = 0, srms = 0;
    axyb_status st = axyb_plan_select(&model, &base, &tool, p.q, p.count, (size_t)a->count, NULL, 0,
                                      &o, chosen, &smax, &srms, &err);
    if (st != AXYB_OK) {
        if (st == AXYB_EINPUT && err.index >= 0 && p.text != NULL)
            escape_printf(stderr, "%s:%d: %s\n", name, p.line[err.index], err.message);
        else
            escape_printf(stderr, "axyb-plan: %s\n", err.message);
        free(chosen);
        pool_free(&p);
        return st == AXYB_EDEGENERATE ? EXIT_DEGENERATE
               : st == AXYB_ENOMEM    ? EXIT_FAIL
                                      : EXIT_INPUT;
    }
    for (int j = 0; j < n; j++)
        printf("%sq%d", j ? "," : "", j + 1);
    printf("\n");
    for (long k = 0; k < a->count; k++) {
        const size_t i = chosen[k];
        if (p.text != NULL) {
            printf("%s\n", p.text[i]);
        } else {
            for (int j = 0; j < n; j++)
                printf("%s%.17g", j ? "," : "", p.q[i * (size_t)n + (size_t)j]);
            printf("\n");
        }
    }
    const char *unit = axyb_length_unit_name(a->margs.opt.length_unit);
    fprintf(stderr,
            "axyb-plan: %ld of %zu candidates (%s-optimal%s); predicted 1-sigma tool-point "
            "position error over the pool after them: max %.4g %s, rms %.4g %s%s\n",
            a->count, p.count, a->criterion == AXYB_PLAN_D_OPTIMAL ? "D" : "I",
            a->kinematics ? ", with the kinematic parameters" : "", smax, unit ? unit : "", srms,
            unit ? unit : "",
            a->truth ? "" : " (at the default BASE/TOOL guess; give --truth for yours)");
    free(chosen);
    pool_free(&p);
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "axyb-plan: writing stdout: %s\n", strerror(errno));
        return EXIT_FAIL;
    }
    return EXIT_OK;
}

int main(int argc, char **argv)
{
    if (argc == 2 && strcmp(argv[1], "--version") == 0) {
        printf("axyb-plan " AXYB_VERSION_STRING "\n");
        return 0;
    }
    plan_args args;
    int rc = plan_parse_args(argc, argv, &args);
    if (rc >= 0)
        return rc;
    return plan_run(&args);
}
