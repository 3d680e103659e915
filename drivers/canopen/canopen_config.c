/* axyb CANopen driver — options (see canopen.h for the list). */
#include "canopen_config.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void where(const driver_option *o, char *buf, size_t len)
{
    if (o->line > 0)
        snprintf(buf, len, "line %d: %s", o->line, o->key);
    else
        snprintf(buf, len, "option %s", o->key);
}

#define OPT_FAIL(o, ...)                                                                           \
    do {                                                                                           \
        char w_[96], m_[256];                                                                      \
        where((o), w_, sizeof w_);                                                                 \
        snprintf(m_, sizeof m_, __VA_ARGS__);                                                      \
        snprintf(err, err_len, "%s: %s", w_, m_);                                                  \
        return -1;                                                                                 \
    } while (0)

/* Decimal, or hexadecimal with 0x; the whole string must be the number. */
static int parse_long(const char *s, long *out)
{
    if (s == NULL || *s == '\0')
        return -1;
    const char *p = s;
    if (*p == '+' || *p == '-')
        p++;
    int base = (p[0] == '0' && (p[1] == 'x' || p[1] == 'X')) ? 16 : 10;
    char *end;
    errno = 0;
    long v = strtol(s, &end, base);
    if (errno != 0 || end == s || *end != '\0')
        return -1;
    *out = v;
    return 0;
}

static int parse_double(const char *s, double *out)
{
    if (s == NULL || *s == '\0')
        return -1;
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno != 0 || end == s || *end != '\0' || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

void canopen_joint_default(canopen_joint_map *jm, int j, double scale)
{
    jm->node = j + 1;
    jm->pdo = 1;
    jm->byte = 0;
    jm->scale = scale;
    jm->sign = 1;
    jm->offset_rad = 0.0;
}

/* "node=1 pdo=1 byte=0 scale=... sign=+1 offset_rad=..." */
static int parse_joint(const driver_option *o, int j, canopen_joint_map *jm, double def_scale,
                       char *err, size_t err_len)
{
    canopen_joint_default(jm, j, def_scale);
    char buf[512];
    if (strlen(o->value) >= sizeof buf)
        OPT_FAIL(o, "value longer than %zu characters", sizeof buf - 1);
    strcpy(buf, o->value);
    int seen_scale = 0, seen_cpr = 0;
    unsigned seen = 0;
    static const char *const fields[] = {"node",           "pdo",  "byte",      "scale",
                                         "counts_per_rev", "sign", "offset_rad"};
    char *save = NULL;
    for (char *tok = strtok_r(buf, " \t,", &save); tok != NULL;
         tok = strtok_r(NULL, " \t,", &save)) {
        char *eq = strchr(tok, '=');
        if (eq == NULL)
            OPT_FAIL(o,
                     "'%s' is not field=value (fields: node pdo byte scale counts_per_rev "
                     "sign offset_rad)",
                     tok);
        *eq = '\0';
        const char *val = eq + 1;
        unsigned f;
        for (f = 0; f < sizeof fields / sizeof fields[0]; f++)
            if (strcmp(tok, fields[f]) == 0)
                break;
        if (f == sizeof fields / sizeof fields[0])
            OPT_FAIL(o,
                     "unknown field '%s' (fields: node pdo byte scale counts_per_rev sign "
                     "offset_rad)",
                     tok);
        if (seen & (1u << f))
            OPT_FAIL(o, "field '%s' given twice", tok);
        seen |= 1u << f;
        long l;
        double d;
        switch (f) {
        case 0:
            if (parse_long(val, &l) < 0 || l < 1 || l > CANOPEN_NODE_MAX)
                OPT_FAIL(o, "node=%s: expected a node id 1..%d", val, CANOPEN_NODE_MAX);
            jm->node = (int)l;
            break;
        case 1:
            if (parse_long(val, &l) < 0 || l < 1 || l > CANOPEN_PDO_MAX)
                OPT_FAIL(o, "pdo=%s: expected a TPDO number 1..%d", val, CANOPEN_PDO_MAX);
            jm->pdo = (int)l;
            break;
        case 2:
            if (parse_long(val, &l) < 0 || l < 0 || l > CAN_MAX_DLEN - 4)
                OPT_FAIL(o, "byte=%s: expected a byte offset 0..%d (an INT32 needs 4 bytes)", val,
                         CAN_MAX_DLEN - 4);
            jm->byte = (int)l;
            break;
        case 3:
            if (parse_double(val, &d) < 0 || !(d > 0))
                OPT_FAIL(o, "scale=%s: expected a number > 0 (rad per count)", val);
            jm->scale = d;
            seen_scale = 1;
            break;
        case 4:
            if (parse_double(val, &d) < 0 || !(d > 0))
                OPT_FAIL(o, "counts_per_rev=%s: expected a number > 0", val);
            jm->scale = 2.0 * M_PI / d;
            seen_cpr = 1;
            break;
        case 5:
            if (strcmp(val, "+1") == 0 || strcmp(val, "1") == 0 || strcmp(val, "+") == 0)
                jm->sign = 1;
            else if (strcmp(val, "-1") == 0 || strcmp(val, "-") == 0)
                jm->sign = -1;
            else
                OPT_FAIL(o, "sign=%s: expected +1 or -1", val);
            break;
        case 6:
            if (parse_double(val, &d) < 0)
                OPT_FAIL(o, "offset_rad=%s: expected a finite number", val);
            jm->offset_rad = d;
            break;
        }
    }
    if (seen_scale && seen_cpr)
        OPT_FAIL(o, "give scale or counts_per_rev, not both");
    return 0;
}

static const driver_option *find_dup(const driver_option *opts, size_t i)
{
    for (size_t k = 0; k < i; k++)
        if (strcmp(opts[k].key, opts[i].key) == 0)
            return &opts[k];
    return NULL;
}

static int joint_index(const char *key)
{
    if (strncmp(key, "joint", 5) != 0 || key[5] < '1' || key[5] > '9')
        return -1;
    long l;
    if (parse_long(key + 5, &l) < 0 || l < 1 || l > 99)
        return -1;
    return (int)l;
}

int canopen_config_parse(const driver_option *opts, size_t n_opts, canopen_config *cfg, char *err,
                         size_t err_len)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->input = CANOPEN_INPUT_NONE;
    cfg->fd = -1;
    cfg->sync = 1;
    cfg->sync_hz = 0.0;
    cfg->window_us = 2000;
    cfg->timeout_ms = 500;
    cfg->map.num_joints = 6;
    snprintf(cfg->robot_id, sizeof cfg->robot_id, "robot");
    double cpr = CANOPEN_DEFAULT_COUNTS_PER_REV;
    const driver_option *input_opt = NULL, *pace_opt = NULL, *sync_hz_opt = NULL;

    /* Pass 1: everything but jointK, so `joints` and `counts_per_rev` may come in any order. */
    for (size_t i = 0; i < n_opts; i++) {
        const driver_option *o = &opts[i];
        const char *v = o->value ? o->value : "";
        const driver_option *dup = find_dup(opts, i);
        if (dup != NULL)
            OPT_FAIL(o, "given twice (first at line %d)", dup->line);
        long l;
        double d;
        if (strcmp(o->key, "source") == 0) {
            continue;
        } else if (strcmp(o->key, "interface") == 0 || strcmp(o->key, "candump") == 0 ||
                   strcmp(o->key, "fd") == 0) {
            if (input_opt != NULL)
                OPT_FAIL(o, "the input is already given by '%s'; use one of interface, candump, fd",
                         input_opt->key);
            input_opt = o;
            if (o->key[0] == 'i') {
                if (*v == '\0' || strlen(v) >= IF_NAMESIZE)
                    OPT_FAIL(o, "'%s': an interface name has 1..%d characters", v, IF_NAMESIZE - 1);
                cfg->input = CANOPEN_INPUT_INTERFACE;
                snprintf(cfg->interface, sizeof cfg->interface, "%s", v);
            } else if (o->key[0] == 'c') {
                if (*v == '\0' || strlen(v) >= sizeof cfg->candump)
                    OPT_FAIL(o, "expected a file name");
                cfg->input = CANOPEN_INPUT_CANDUMP;
                snprintf(cfg->candump, sizeof cfg->candump, "%s", v);
            } else {
                if (parse_long(v, &l) < 0 || l < 0 || l > 1000000)
                    OPT_FAIL(o, "'%s': expected an open file descriptor number", v);
                cfg->input = CANOPEN_INPUT_FD;
                cfg->fd = (int)l;
            }
        } else if (strcmp(o->key, "candump_pace") == 0) {
            pace_opt = o;
            if (strcmp(v, "realtime") == 0)
                cfg->pace_fast = 0;
            else if (strcmp(v, "fast") == 0)
                cfg->pace_fast = 1;
            else
                OPT_FAIL(o, "'%s': expected realtime or fast", v);
        } else if (strcmp(o->key, "joints") == 0) {
            if (parse_long(v, &l) < 0 || l < 1 || l > SAMPLE_MAX_JOINTS)
                OPT_FAIL(o, "'%s': expected 1..%d", v, SAMPLE_MAX_JOINTS);
            cfg->map.num_joints = (int)l;
        } else if (strcmp(o->key, "counts_per_rev") == 0) {
            if (parse_double(v, &d) < 0 || !(d > 0))
                OPT_FAIL(o, "'%s': expected a number > 0", v);
            cpr = d;
        } else if (strcmp(o->key, "sync") == 0) {
            if (strcmp(v, "on") == 0)
                cfg->sync = 1;
            else if (strcmp(v, "off") == 0)
                cfg->sync = 0;
            else
                OPT_FAIL(o, "'%s': expected on or off", v);
        } else if (strcmp(o->key, "sync_hz") == 0) {
            if (parse_double(v, &d) < 0 || d < 0 || d > 10000)
                OPT_FAIL(o, "'%s': expected 0 (no SYNC producer) .. 10000", v);
            cfg->sync_hz = d;
            sync_hz_opt = o;
        } else if (strcmp(o->key, "window_us") == 0) {
            if (parse_long(v, &l) < 0 || l < 1 || l > 1000000)
                OPT_FAIL(o, "'%s': expected 1..1000000 microseconds", v);
            cfg->window_us = l;
        } else if (strcmp(o->key, "timeout_ms") == 0) {
            if (parse_long(v, &l) < 0 || l < 1 || l > 3600000)
                OPT_FAIL(o, "'%s': expected 1..3600000 milliseconds", v);
            cfg->timeout_ms = (int)l;
        } else if (strcmp(o->key, "robot_id") == 0) {
            if (*v == '\0' || strlen(v) >= SAMPLE_ID_LEN)
                OPT_FAIL(o, "'%s': expected 1..%d characters", v, SAMPLE_ID_LEN - 1);
            snprintf(cfg->robot_id, sizeof cfg->robot_id, "%s", v);
        } else if (joint_index(o->key) < 0) {
            OPT_FAIL(o, "unknown option (known: interface candump fd candump_pace joints "
                        "counts_per_rev jointK sync sync_hz window_us timeout_ms robot_id)");
        }
    }
    double scale = 2.0 * M_PI / cpr;
    for (int j = 0; j < cfg->map.num_joints; j++)
        canopen_joint_default(&cfg->map.joint[j], j, scale);

    /* Pass 2: jointK. */
    for (size_t i = 0; i < n_opts; i++) {
        const driver_option *o = &opts[i];
        int k = joint_index(o->key);
        if (k < 0)
            continue;
        if (k > cfg->map.num_joints)
            OPT_FAIL(o, "joint%d given but joints = %d", k, cfg->map.num_joints);
        if (parse_joint(o, k - 1, &cfg->map.joint[k - 1], scale, err, err_len) < 0)
            return -1;
    }

    if (cfg->input == CANOPEN_INPUT_NONE) {
        snprintf(err, err_len, "canopen: no input: give interface = IF, candump = FILE or fd = N");
        return -1;
    }
    if (pace_opt != NULL && cfg->input != CANOPEN_INPUT_CANDUMP)
        OPT_FAIL(pace_opt, "only meaningful with candump = FILE");
    if (sync_hz_opt != NULL && cfg->sync_hz > 0) {
        if (cfg->input == CANOPEN_INPUT_CANDUMP)
            OPT_FAIL(sync_hz_opt, "a candump replay cannot be sent SYNC; use sync_hz = 0");
        if (!cfg->sync)
            OPT_FAIL(sync_hz_opt, "producing SYNC needs sync = on");
    }
    char why[200];
    if (canopen_map_index(&cfg->map, why, sizeof why) < 0) {
        snprintf(err, err_len, "canopen: %s", why);
        return -1;
    }
    return 0;
}
