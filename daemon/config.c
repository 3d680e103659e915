/* axybd — configuration parser. inih does the INI syntax; this file knows the keys.
 *
 * inih's handler is not told the line it is called for (Debian builds it without
 * INI_HANDLER_LINENO), so the text is fed through our own reader, which counts lines and also
 * sees section headers (inih never reports a section without keys) and over-long lines. */
#include "config.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <ini.h>

#include "axyb/solve.h"
#include "axyb/formats.h"
#include "lcmrx.h"
#include "guidance.h"

#define MAX_LINE 200 /* inih's INI_MAX_LINE: the buffer our reader fills */
#define MAX_SEEN 128

typedef struct seen_key {
    char section[16];
    char key[64];
} seen_key;

typedef struct parser {
    const char *text;
    size_t len;
    size_t pos;
    int line;          /* line of the chunk last returned by the reader */
    int at_line_start; /* the next chunk starts a new line */
    char section[64];  /* the section the reader saw last, as written */
    int section_known;
    config *cfg;
    config_errors *errs;
    seen_key seen[MAX_SEEN];
    int n_seen;
    int model_line, model_file_line, tracker_id_line, joints_id_line;
} parser;

static void error_add(config_errors *errs, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void error_add(config_errors *errs, int line, const char *fmt, ...)
{
    for (int i = 0; i < errs->count; i++) {
        if (errs->items[i].line == line && line > 0)
            return; /* one error per line is enough, and inih may report it twice */
    }
    if (errs->count >= CONFIG_MAX_ERRORS) {
        errs->truncated = 1;
        return;
    }
    config_error *e = &errs->items[errs->count++];
    e->line = line;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    va_end(ap);
}

static int cmp_error(const void *a, const void *b)
{
    const config_error *x = a, *y = b;
    return (x->line > y->line) - (x->line < y->line);
}

static const char *const sections[] = {"lcm",   "tracker",  "joints", "robot",      "station",
                                       "solve", "commands", "state",  "continuous", "guidance"};

static int section_is_known(const char *name)
{
    for (size_t i = 0; i < sizeof sections / sizeof sections[0]; i++) {
        if (strcmp(sections[i], name) == 0)
            return 1;
    }
    if (strcmp(name, "drift") == 0) /* daemon/drift.h */
        return 1;
    return 0;
}

/* Notes a section header so that even an empty unknown section is reported with its line. */
static void reader_section(parser *p, const char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    if (*s != '[')
        return;
    const char *end = strchr(s, ']');
    if (end == NULL)
        return; /* inih reports the syntax error */
    size_t n = (size_t)(end - s - 1);
    if (n >= sizeof p->section)
        n = sizeof p->section - 1;
    memcpy(p->section, s + 1, n);
    p->section[n] = '\0';
    p->section_known = section_is_known(p->section);
    if (!p->section_known)
        error_add(p->errs, p->line, "unknown section [%s]", p->section);
}

/* fgets-like reader over the in-memory text. */
static char *reader(char *str, int num, void *stream)
{
    parser *p = stream;
    if (p->pos >= p->len || num < 2)
        return NULL;
    if (p->at_line_start)
        p->line++;
    size_t n = 0;
    while (p->pos < p->len && n < (size_t)num - 1) {
        char c = p->text[p->pos++];
        if (c == '\0')
            c = ' '; /* an embedded NUL would cut the line short silently */
        str[n++] = c;
        if (c == '\n')
            break;
    }
    str[n] = '\0';
    p->at_line_start = n > 0 && str[n - 1] == '\n';
    if (!p->at_line_start && p->pos < p->len) {
        /* The line does not fit: report it and skip the rest so inih never sees a fragment. */
        error_add(p->errs, p->line, "line too long (at most %d characters)", MAX_LINE - 3);
        while (p->pos < p->len && p->text[p->pos] != '\n')
            p->pos++;
        if (p->pos < p->len)
            p->pos++;
        p->at_line_start = 1;
        str[0] = ';'; /* hand inih a comment instead */
        str[1] = '\0';
        return str;
    }
    reader_section(p, str);
    return str;
}

static int parse_double(parser *p, const char *key, const char *v, double lo, double hi,
                        double *out)
{
    char *end;
    errno = 0;
    double d = strtod(v, &end);
    if (end == v || *end != '\0' || errno == ERANGE || !isfinite(d)) {
        error_add(p->errs, p->line, "%s: '%s' is not a number", key, v);
        return -1;
    }
    if (d < lo || d > hi) {
        error_add(p->errs, p->line, "%s: %g is out of range [%g, %g]", key, d, lo, hi);
        return -1;
    }
    *out = d;
    return 0;
}

static int parse_int(parser *p, const char *key, const char *v, long lo, long hi, int *out)
{
    char *end;
    errno = 0;
    long l = strtol(v, &end, 10);
    if (end == v || *end != '\0' || errno == ERANGE) {
        error_add(p->errs, p->line, "%s: '%s' is not an integer", key, v);
        return -1;
    }
    if (l < lo || l > hi) {
        error_add(p->errs, p->line, "%s: %ld is out of range [%ld, %ld]", key, l, lo, hi);
        return -1;
    }
    *out = (int)l;
    return 0;
}

static int parse_bool(parser *p, const char *key, const char *v, int *out)
{
    static const char *const yes[] = {"true", "yes", "on", "1"};
    static const char *const no[] = {"false", "no", "off", "0"};
    for (size_t i = 0; i < 4; i++) {
        if (strcasecmp(v, yes[i]) == 0) {
            *out = 1;
            return 0;
        }
        if (strcasecmp(v, no[i]) == 0) {
            *out = 0;
            return 0;
        }
    }
    error_add(p->errs, p->line, "%s: '%s' is not a boolean (true/false)", key, v);
    return -1;
}

static int parse_string(parser *p, const char *key, const char *v, char *out, size_t size,
                        int allow_empty)
{
    size_t n = strlen(v);
    if (n == 0 && !allow_empty) {
        error_add(p->errs, p->line, "%s: empty value", key);
        return -1;
    }
    if (n >= size) {
        error_add(p->errs, p->line, "%s: value too long (at most %zu characters)", key, size - 1);
        return -1;
    }
    memcpy(out, v, n + 1);
    return 0;
}

static int parse_channel(parser *p, const char *key, const char *v, char *out)
{
    /* LCM channel names are at most 63 characters. */
    for (const char *c = v; *c; c++) {
        if (!isgraph((unsigned char)*c)) {
            error_add(p->errs, p->line,
                      "%s: channel names may not contain spaces or control "
                      "characters",
                      key);
            return -1;
        }
    }
    return parse_string(p, key, v, out, 64, 0);
}

static void input_option(parser *p, config_input *in, const char *key, const char *v)
{
    if (in->n_options >= CONFIG_MAX_DRIVER_OPTIONS) {
        error_add(p->errs, p->line, "too many driver options (at most %d)",
                  CONFIG_MAX_DRIVER_OPTIONS);
        return;
    }
    config_kv *kv = &in->options[in->n_options];
    if (strlen(key) >= sizeof kv->key || strlen(v) >= sizeof kv->value) {
        error_add(p->errs, p->line, "%s: key or value too long", key);
        return;
    }
    strcpy(kv->key, key);
    strcpy(kv->value, v);
    kv->line = p->line;
    in->n_options++;
}

static void handle_input(parser *p, config_input *in, int is_tracker, const char *key,
                         const char *v)
{
    if (strcmp(key, "source") == 0) {
        if (parse_string(p, key, v, in->source, sizeof in->source, 0) == 0)
            in->source_line = p->line;
    } else if (strcmp(key, "channel") == 0) {
        parse_channel(p, key, v, in->channel);
    } else if (strcmp(key, is_tracker ? "target_id" : "robot_id") == 0) {
        if (parse_string(p, key, v, in->id, sizeof in->id, 1) == 0) {
            if (is_tracker)
                p->tracker_id_line = p->line;
            else
                p->joints_id_line = p->line;
        }
    } else {
        input_option(p, in, key, v); /* judged once the source is known */
    }
}

static void handle_key(parser *p, const char *s, const char *k, const char *v)
{
    config *c = p->cfg;
    if (strcmp(s, "lcm") == 0) {
        if (strcmp(k, "url") == 0) {
            if (parse_string(p, k, v, c->lcm_url, sizeof c->lcm_url, 1) == 0)
                c->lcm_url_line = p->line;
        } else if (strcmp(k, "calibration_channel") == 0)
            parse_channel(p, k, v, c->calibration_channel);
        else if (strcmp(k, "status_channel") == 0)
            parse_channel(p, k, v, c->status_channel);
        else if (strcmp(k, "guidance_channel") == 0)
            parse_channel(p, k, v, c->guidance_channel);
        else if (strcmp(k, "batch_ms") == 0)
            parse_double(p, k, v, 0.0, 50.0, &c->batch_ms);
        else if (strcmp(k, "queue_capacity") == 0)
            parse_int(p, k, v, 1, 100000, &c->queue_capacity);
        else if (strcmp(k, "max_message_size") == 0) {
            if (parse_int(p, k, v, 256, 16 << 20, &c->max_message_size) == 0)
                c->max_message_size_line = p->line;
        } else if (strcmp(k, "input_buffer_bytes") == 0)
            parse_int(p, k, v, 64 << 10, 256 << 20, &c->input_buffer_bytes);
        else if (strcmp(k, "key_file") == 0) {
            if (parse_string(p, k, v, c->lcm_key_file, sizeof c->lcm_key_file, 1) == 0)
                c->lcm_key_file_line = p->line;
        } else
            goto unknown;
    } else if (strcmp(s, "tracker") == 0) {
        handle_input(p, &c->tracker, 1, k, v);
    } else if (strcmp(s, "joints") == 0) {
        handle_input(p, &c->joints, 0, k, v);
    } else if (strcmp(s, "robot") == 0) {
        if (strcmp(k, "model") == 0) {
            if (parse_string(p, k, v, c->robot_model, sizeof c->robot_model, 0) == 0)
                p->model_line = c->robot_model_line = p->line;
        } else if (strcmp(k, "model_file") == 0) {
            if (parse_string(p, k, v, c->robot_model_file, sizeof c->robot_model_file, 0) == 0)
                p->model_file_line = c->robot_model_file_line = p->line;
        } else if (strcmp(k, "base_link") == 0) {
            parse_string(p, k, v, c->robot_base_link, sizeof c->robot_base_link, 0);
        } else if (strcmp(k, "tip_link") == 0) {
            parse_string(p, k, v, c->robot_tip_link, sizeof c->robot_tip_link, 0);
        } else if (strcmp(k, "length_unit") == 0) {
            if (axyb_length_unit_parse(v, &c->robot_length_unit, NULL) != AXYB_OK)
                error_add(p->errs, p->line, "length_unit: '%s' must be mm or m", v);
        } else {
            goto unknown;
        }
    } else if (strcmp(s, "station") == 0) {
        if (strcmp(k, "settle_time") == 0)
            parse_double(p, k, v, 0.01, 60.0, &c->settle_time);
        else if (strcmp(k, "joint_still_deg") == 0)
            parse_double(p, k, v, 1e-6, 10.0, &c->joint_still_deg);
        else if (strcmp(k, "spread_pos") == 0)
            parse_double(p, k, v, 1e-9, 1e6, &c->spread_pos);
        else if (strcmp(k, "spread_rot_deg") == 0)
            parse_double(p, k, v, 1e-9, 90.0, &c->spread_rot_deg);
        else if (strcmp(k, "min_samples") == 0)
            parse_int(p, k, v, 1, 100000, &c->min_samples);
        else if (strcmp(k, "max_dropout") == 0)
            parse_double(p, k, v, 0.0, 1.0, &c->max_dropout);
        else if (strcmp(k, "max_latency") == 0)
            parse_double(p, k, v, 0.0, 10.0, &c->max_latency);
        else if (strcmp(k, "max_future") == 0)
            parse_double(p, k, v, 0.0, 3600.0, &c->max_future);
        else if (strcmp(k, "max_age") == 0)
            parse_double(p, k, v, 0.0, 3600.0, &c->max_age);
        else if (strcmp(k, "auto_detect") == 0)
            parse_bool(p, k, v, &c->auto_detect);
        else if (strcmp(k, "mode") == 0) {
            if (strcmp(v, "stations") == 0)
                c->station_mode = CONFIG_MODE_STATIONS;
            else if (strcmp(v, "continuous") == 0)
                c->station_mode = CONFIG_MODE_CONTINUOUS;
            else if (strcmp(v, "both") == 0)
                c->station_mode = CONFIG_MODE_BOTH;
            else
                error_add(p->errs, p->line, "mode: '%s' is not one of stations, continuous, both",
                          v);
        } else
            goto unknown;
    } else if (strcmp(s, "continuous") == 0) {
        if (strcmp(k, "window_s") == 0)
            parse_double(p, k, v, 5.0, 600.0, &c->cont_window_s);
        else if (strcmp(k, "solve_interval_s") == 0)
            parse_double(p, k, v, 1.0, 3600.0, &c->cont_solve_interval_s);
        else if (strcmp(k, "max_rate_hz") == 0)
            parse_double(p, k, v, 10.0, 10000.0, &c->cont_max_rate_hz);
        else if (strcmp(k, "max_offset_ms") == 0)
            parse_double(p, k, v, 1.0, 1000.0, &c->cont_max_offset_ms);
        else if (strcmp(k, "pair_spacing_ms") == 0 && strcmp(v, "auto") == 0)
            c->cont_pair_spacing_ms = AXYB_STREAM_SPACING_AUTO;
        else if (strcmp(k, "pair_spacing_ms") == 0)
            parse_double(p, k, v, 0.0, 10000.0, &c->cont_pair_spacing_ms);
        else if (strcmp(k, "dejitter") == 0)
            parse_bool(p, k, v, &c->cont_dejitter);
        else
            goto unknown;
    } else if (strcmp(s, "solve") == 0) {
        if (strcmp(k, "method") == 0) {
            axyb_method m;
            axyb_error e;
            if (axyb_method_from_name(v, &m, &e) != AXYB_OK)
                error_add(p->errs, p->line, "method: '%s' is not one of auto, ml, zhuang, shah, li",
                          v);
            else if (parse_string(p, k, v, c->method, sizeof c->method, 0) == 0)
                c->method_line = p->line;
        } else if (strcmp(k, "min_pairs") == 0) {
            parse_int(p, k, v, 3, 100000, &c->min_pairs);
        } else if (strcmp(k, "max_pairs") == 0) {
            parse_int(p, k, v, 3, 100000, &c->max_pairs);
        } else if (strcmp(k, "sigma_rot_deg") == 0) {
            parse_double(p, k, v, 0.0, 90.0, &c->sigma_rot_deg);
        } else if (strcmp(k, "sigma_pos") == 0) {
            parse_double(p, k, v, 0.0, 1e6, &c->sigma_pos);
        } else if (strcmp(k, "robust") == 0) {
            parse_bool(p, k, v, &c->robust);
        } else if (strcmp(k, "kinematics") == 0) {
            parse_bool(p, k, v, &c->kinematics);
            c->kinematics_line = p->line;
        } else if (strcmp(k, "kinematics_min_pairs") == 0) {
            /* At least 10: a 6-joint DH robot has ~30 identifiable parameters besides BASE/TOOL,
             * 6 residuals a pair; fewer pairs than that cannot determine them. */
            if (parse_int(p, k, v, 10, 100000, &c->kinematics_min_pairs) == 0)
                c->kinematics_min_pairs_line = p->line;
        } else {
            goto unknown;
        }
    } else if (strcmp(s, "commands") == 0) {
        if (strcmp(k, "enabled") == 0) {
            if (parse_bool(p, k, v, &c->commands_enabled) == 0)
                c->commands_enabled_line = p->line;
        } else if (strcmp(k, "channel") == 0) {
            parse_channel(p, k, v, c->command_channel);
        } else if (strcmp(k, "key_file") == 0) {
            if (parse_string(p, k, v, c->command_key_file, sizeof c->command_key_file, 1) == 0)
                c->command_key_file_line = p->line;
        } else
            goto unknown;
    } else if (strcmp(s, "drift") == 0) {
        if (strcmp(k, "enabled") == 0)
            parse_bool(p, k, v, &c->drift_enabled);
        else if (strcmp(k, "alpha") == 0)
            parse_double(p, k, v, 1e-12, 0.5, &c->drift_alpha);
        else if (strcmp(k, "consecutive") == 0)
            parse_int(p, k, v, 1, 100, &c->drift_consecutive);
        else
            goto unknown;
    } else if (strcmp(s, "state") == 0) {
        if (strcmp(k, "directory") == 0) {
            if (parse_string(p, k, v, c->state_directory, sizeof c->state_directory, 0) == 0) {
                c->state_directory_line = p->line;
                if (v[0] != '/')
                    error_add(p->errs, p->line,
                              "directory: '%s' is a relative path (give an absolute one)", v);
            }
        } else
            goto unknown;
    } else if (strcmp(s, "guidance") == 0) {
        if (strcmp(k, "enabled") == 0)
            parse_bool(p, k, v, &c->guidance_enabled);
        else if (strcmp(k, "candidates") == 0) {
            if (parse_string(p, k, v, c->guidance_candidates, sizeof c->guidance_candidates, 1) ==
                0)
                c->guidance_candidates_line = p->line;
        } else if (strcmp(k, "samples") == 0)
            parse_int(p, k, v, 1, GUIDANCE_MAX_POOL, &c->guidance_samples);
        else if (strcmp(k, "workspace_samples") == 0)
            parse_int(p, k, v, 1, GUIDANCE_MAX_WORKSPACE, &c->guidance_workspace_samples);
        else if (strcmp(k, "target_std_pos") == 0)
            parse_double(p, k, v, 0.0, 1e6, &c->guidance_target_std_pos);
        else
            goto unknown;
    }
    return;
unknown:
    error_add(p->errs, p->line, "unknown key '%s' in [%s]", k, s);
}

static int handler(void *user, const char *section, const char *name, const char *value)
{
    parser *p = user;
    if (section[0] == '\0') {
        error_add(p->errs, p->line, "key '%s' outside any section", name);
        return 1;
    }
    if (!section_is_known(section))
        return 1; /* already reported at its header */
    if (name[0] == '\0') {
        /* inih accepts "= value"; found by fuzz_config (it reached a driver as option ""). */
        error_add(p->errs, p->line, "empty key in [%s]", section);
        return 1;
    }
    for (int i = 0; i < p->n_seen; i++) {
        if (strcmp(p->seen[i].section, section) == 0 && strcmp(p->seen[i].key, name) == 0) {
            error_add(p->errs, p->line, "duplicate key '%s' in [%s]", name, section);
            return 1;
        }
    }
    if (p->n_seen < MAX_SEEN && strlen(name) < sizeof p->seen[0].key) {
        strcpy(p->seen[p->n_seen].section, section);
        strcpy(p->seen[p->n_seen].key, name);
        p->n_seen++;
    }
    handle_key(p, section, name, value);
    return 1; /* keep going: every error is collected, not only the first */
}

static void check_input(parser *p, config_input *in, const char *section, driver_kind kind)
{
    if (strcmp(in->source, "lcm") == 0) {
        for (int i = 0; i < in->n_options; i++)
            error_add(p->errs, in->options[i].line, "unknown key '%s' in [%s]", in->options[i].key,
                      section);
        return;
    }
    const driver_type *t = driver_find(in->source);
    if (t == NULL) {
        char avail[128] = "lcm";
        for (size_t i = 0; driver_at(i) != NULL; i++) {
            if (driver_at(i)->kind == kind) {
                strncat(avail, ", ", sizeof avail - strlen(avail) - 1);
                strncat(avail, driver_at(i)->name, sizeof avail - strlen(avail) - 1);
            }
        }
        error_add(p->errs, in->source_line,
                  "source: '%s' is not an input this axybd was built with (available: %s)",
                  in->source, avail);
    } else if (t->kind != kind) {
        error_add(p->errs, in->source_line, "source: driver '%s' does not produce %s samples",
                  in->source, kind == DRIVER_TRACKER ? "tracker" : "joint");
    } else if (t->validate != NULL) {
        /* The driver's own option checks, as its open() runs them at start. */
        driver_option opts[CONFIG_MAX_DRIVER_OPTIONS];
        size_t n = config_driver_options(in, opts, CONFIG_MAX_DRIVER_OPTIONS);
        char err[200] = "";
        if (t->validate(opts, n, err, sizeof err) != 0) {
            /* "line N: ..." names the option at fault; otherwise the source line does. */
            int line = in->source_line, used = 0;
            if (sscanf(err, "line %d: %n", &line, &used) < 1 || used == 0)
                used = 0;
            size_t sl = strlen(in->source);
            if (strncmp(err + used, in->source, sl) == 0 && strncmp(err + used + sl, ": ", 2) == 0)
                used += (int)sl + 2; /* "ndi: ..." after our "[tracker] ndi: " */
            error_add(p->errs, line, "[%s] %s: %s", section, in->source, err + used);
        }
    }
}

/* The providers LCM 1.3 knows (lcm_create refuses any other); the rest of the URL is checked by
 * the provider when it is created. */
static void check_lcm_url(config_errors *errs, const config *c)
{
    if (c->lcm_url[0] == '\0')
        return;
    static const char *const providers[] = {"udpm", "mpudpm", "file", "tcpq", "memq"};
    const char *sep = strstr(c->lcm_url, "://");
    if (sep != NULL) {
        size_t n = (size_t)(sep - c->lcm_url);
        for (size_t i = 0; i < sizeof providers / sizeof providers[0]; i++) {
            if (strlen(providers[i]) == n && strncmp(providers[i], c->lcm_url, n) == 0) {
                /* udpm inputs are read by lcmrx, which must be able to join the group */
                char why[CONFIG_STR + 96];
                if (lcmrx_is_udpm(c->lcm_url) && lcmrx_check_url(c->lcm_url, why, sizeof why) != 0)
                    error_add(errs, c->lcm_url_line, "url: %s", why);
                return;
            }
        }
    }
    error_add(errs, c->lcm_url_line,
              "url: '%s' is not an LCM URL (PROVIDER://NETWORK?OPTIONS with provider udpm, "
              "mpudpm, file, tcpq or memq)",
              c->lcm_url);
}

void config_default(config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    strcpy(cfg->calibration_channel, "AXYB_CALIBRATION");
    strcpy(cfg->status_channel, "AXYB_STATUS");
    cfg->batch_ms = 4.0;
    cfg->queue_capacity = 20;
    cfg->max_message_size = 4096;
    cfg->input_buffer_bytes = 4 << 20;
    strcpy(cfg->tracker.source, "lcm");
    strcpy(cfg->tracker.channel, "AXYB_TRACKER");
    strcpy(cfg->joints.source, "lcm");
    strcpy(cfg->joints.channel, "AXYB_JOINTS");
    strcpy(cfg->robot_model, "puma560");
    cfg->robot_length_unit = 1e-3;
    cfg->settle_time = 1.0;
    cfg->joint_still_deg = 0.01;
    cfg->spread_pos = 1.0;
    cfg->spread_rot_deg = 0.1;
    cfg->min_samples = 20;
    cfg->max_dropout = 0.3;
    cfg->max_latency = 0.5;
    cfg->max_future = 1.0;
    cfg->max_age = 5.0;
    cfg->auto_detect = 1;
    cfg->station_mode = CONFIG_MODE_STATIONS;
    cfg->cont_window_s = 60.0;
    cfg->cont_solve_interval_s = 10.0;
    cfg->cont_max_rate_hz = 1000.0;
    cfg->cont_max_offset_ms = 100.0;
    cfg->cont_pair_spacing_ms = AXYB_STREAM_SPACING_AUTO;
    cfg->cont_dejitter = 1;
    strcpy(cfg->method, "auto");
    cfg->min_pairs = 3;
    cfg->max_pairs = 200;
    cfg->sigma_rot_deg = 0.0;
    cfg->sigma_pos = 0.0;
    cfg->robust = 1;
    cfg->kinematics = 0;
    cfg->kinematics_min_pairs = 40;
    cfg->commands_enabled = 0;
    strcpy(cfg->command_channel, "AXYB_COMMAND");
    strcpy(cfg->state_directory, "/var/lib/axyb");
    cfg->guidance_enabled = 1; /* the daemon always has the robot model (B_i = FK(q_i)) */
    strcpy(cfg->guidance_channel, "AXYB_GUIDANCE");
    cfg->guidance_samples = 500;
    cfg->guidance_workspace_samples = 100;
    cfg->guidance_target_std_pos = 0.0;
    cfg->drift_enabled = 1;
    cfg->drift_alpha = 0.001;
    cfg->drift_consecutive = 2;
}

int config_parse(const char *text, size_t len, config *cfg, config_errors *errs)
{
    memset(errs, 0, sizeof *errs);
    config_default(cfg);
    parser *p = calloc(1, sizeof *p);
    if (p == NULL) {
        error_add(errs, 0, "out of memory");
        return -1;
    }
    p->text = text;
    p->len = len;
    p->at_line_start = 1;
    p->section_known = 1;
    p->cfg = cfg;
    p->errs = errs;
    int rc = ini_parse_stream(reader, p, handler, p);
    if (rc > 0)
        error_add(errs, rc, "syntax error: expected '[section]' or 'key = value'");
    else if (rc < 0)
        error_add(errs, 0, "out of memory while parsing");
    check_input(p, &cfg->tracker, "tracker", DRIVER_TRACKER);
    check_input(p, &cfg->joints, "joints", DRIVER_JOINTS);
    check_lcm_url(errs, cfg);
    if (p->model_line && p->model_file_line)
        error_add(errs, p->model_file_line, "model_file: give either model or model_file");
    if (cfg->commands_enabled && cfg->command_key_file[0] == '\0')
        error_add(errs, cfg->commands_enabled_line,
                  "enabled: commands need [commands] key_file (a key shared with axyb-command; "
                  "axyb-command --new-key FILE writes one): unsigned commands are refused");
    /* The input receiver holds the buffer plus two messages being reassembled (daemon/lcmrx.h);
     * a buffer that cannot take a few messages would drop valid ones for no reason. */
    if (cfg->max_message_size > cfg->input_buffer_bytes / 4)
        error_add(errs, cfg->max_message_size_line,
                  "max_message_size: %d bytes is over a quarter of [lcm] input_buffer_bytes (%d)",
                  cfg->max_message_size, cfg->input_buffer_bytes);
    if (cfg->min_pairs > cfg->max_pairs)
        error_add(errs, 0, "[solve] min_pairs (%d) exceeds max_pairs (%d)", cfg->min_pairs,
                  cfg->max_pairs);
    if (cfg->kinematics && cfg->kinematics_min_pairs > cfg->max_pairs)
        error_add(errs, cfg->kinematics_min_pairs_line,
                  "kinematics_min_pairs (%d) exceeds [solve] max_pairs (%d): the kinematic "
                  "calibration would never run",
                  cfg->kinematics_min_pairs, cfg->max_pairs);
    cfg->model.joints = 0;
    int model_line = p->model_line;
    free(p);
    if (cfg->robot_model_file[0] == '\0') {
        axyb_error e;
        axyb_model_options mo;
        config_model_options(cfg, &mo);
        if (axyb_model_builtin_opt(cfg->robot_model, &mo, &cfg->model, &e) != AXYB_OK)
            error_add(errs, model_line, "model: %s", e.message);
    }
    qsort(errs->items, (size_t)errs->count, sizeof errs->items[0], cmp_error);
    return errs->count > 0 ? -1 : 0;
}

int config_lcm_replayed(const config *cfg)
{
    const char *url = cfg->lcm_url[0] ? cfg->lcm_url : getenv("LCM_DEFAULT_URL");
    return url != NULL && strncmp(url, "file://", 7) == 0;
}

double config_max_age(const config *cfg)
{
    return config_lcm_replayed(cfg) ? 0.0 : cfg->max_age;
}

void config_model_options(const config *cfg, axyb_model_options *out)
{
    axyb_model_options_default(out);
    out->base_link = cfg->robot_base_link;
    out->tip_link = cfg->robot_tip_link;
    out->length_unit = cfg->robot_length_unit;
}

static char *read_file(const char *path, size_t *len, char *err, size_t err_len)
{
    /* O_NONBLOCK: opening a FIFO must not wait for a writer; only regular files are read. */
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0) {
        snprintf(err, err_len, "cannot open: %s", strerror(errno));
        return NULL;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, err_len, "not a regular file");
        close(fd);
        return NULL;
    }
    FILE *f = fdopen(fd, "rb");
    if (f == NULL) {
        snprintf(err, err_len, "cannot open: %s", strerror(errno));
        close(fd);
        return NULL;
    }
    size_t cap = 4096, n = 0;
    char *buf = malloc(cap);
    while (buf != NULL) {
        n += fread(buf + n, 1, cap - n - 1, f);
        if (n < cap - 1)
            break;
        if (cap > (64u << 20)) {
            snprintf(err, err_len, "file larger than 64 MiB");
            free(buf);
            fclose(f);
            return NULL;
        }
        cap *= 2;
        char *nb = realloc(buf, cap);
        if (nb == NULL)
            free(buf);
        buf = nb;
    }
    int failed = ferror(f);
    fclose(f);
    if (buf == NULL || failed) {
        snprintf(err, err_len, "%s", buf == NULL ? "out of memory" : "read error");
        free(buf);
        return NULL;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* A key file named in the config, relative to the config's directory when not absolute. */
static void load_key(const char *config_path, const char *file, int line, const char *key,
                     axyb_auth_key *out, config_errors *errs)
{
    char kpath[2 * CONFIG_STR];
    const char *slash = strrchr(config_path, '/');
    if (file[0] == '/' || slash == NULL)
        snprintf(kpath, sizeof kpath, "%s", file);
    else
        snprintf(kpath, sizeof kpath, "%.*s/%s", (int)(slash - config_path), config_path, file);
    char err[CONFIG_STR + 160];
    if (axyb_auth_key_load(kpath, out, err, sizeof err) != 0)
        error_add(errs, line, "%s: %s", key, err);
}

static int load_keys(const char *path, config *cfg, config_errors *errs)
{
    int before = errs->count;
    if (cfg->lcm_key_file[0] != '\0')
        load_key(path, cfg->lcm_key_file, cfg->lcm_key_file_line, "key_file", &cfg->lcm_key, errs);
    if (cfg->command_key_file[0] != '\0')
        load_key(path, cfg->command_key_file, cfg->command_key_file_line, "key_file",
                 &cfg->command_key, errs);
    if (errs->count == before)
        return 0;
    qsort(errs->items, (size_t)errs->count, sizeof errs->items[0], cmp_error);
    return -1;
}

int config_load(const char *path, config *cfg, config_errors *errs)
{
    memset(errs, 0, sizeof *errs);
    size_t len = 0;
    char msg[160];
    char *text = read_file(path, &len, msg, sizeof msg);
    if (text == NULL) {
        config_default(cfg);
        error_add(errs, 0, "%s", msg);
        return -1;
    }
    int rc = config_parse(text, len, cfg, errs);
    free(text);
    if (cfg->robot_model_file[0] != '\0') {
        char mpath[2 * CONFIG_STR];
        if (cfg->robot_model_file[0] == '/') {
            snprintf(mpath, sizeof mpath, "%s", cfg->robot_model_file);
        } else {
            const char *slash = strrchr(path, '/');
            int dir = slash ? (int)(slash - path) : 1;
            snprintf(mpath, sizeof mpath, "%.*s/%s", dir, slash ? path : ".",
                     cfg->robot_model_file);
        }
        snprintf(cfg->robot_model_path, sizeof cfg->robot_model_path, "%s", mpath);
        char *mtext = read_file(mpath, &len, msg, sizeof msg);
        if (mtext == NULL) {
            error_add(errs, cfg->robot_model_file_line, "model_file: %s: %s", mpath, msg);
        } else {
            axyb_error e;
            axyb_model_options mo;
            config_model_options(cfg, &mo);
            if (axyb_model_load(mpath, mtext, len, &mo, &cfg->model, &e) != AXYB_OK) {
                if (e.line > 0)
                    error_add(errs, cfg->robot_model_file_line, "model_file: %s:%d: %s", mpath,
                              e.line, e.message);
                else /* the file as a whole, e.g. a URDF's leaves */
                    error_add(errs, cfg->robot_model_file_line, "model_file: %s: %s", mpath,
                              e.message);
            }
            free(mtext);
        }
    }
    if (load_keys(path, cfg, errs) != 0)
        rc = -1;
    if (cfg->guidance_candidates[0] != '\0') {
        /* Relative to the config's directory, like model_file; read here so that
         * --check-config reports its errors (FILE:LINE) too. */
        const char *slash = strrchr(path, '/');
        if (cfg->guidance_candidates[0] == '/' || slash == NULL)
            snprintf(cfg->guidance_candidates_path, sizeof cfg->guidance_candidates_path, "%s",
                     cfg->guidance_candidates);
        else
            snprintf(cfg->guidance_candidates_path, sizeof cfg->guidance_candidates_path, "%.*s/%s",
                     (int)(slash - path), path, cfg->guidance_candidates);
        char gerr[sizeof errs->items[0].message];
        double *q = NULL;
        size_t n = 0;
        if (cfg->model.joints > 0 &&
            guidance_read_candidates(cfg->guidance_candidates_path, &cfg->model, &q, &n, gerr,
                                     sizeof gerr) != 0)
            error_add(errs, cfg->guidance_candidates_line, "candidates: %s", gerr);
        free(q);
    }
    /* $STATE_DIRECTORY (systemd's StateDirectory=) replaces [state] directory: the daemon
     * checks that one itself. */
    const char *env = getenv("STATE_DIRECTORY");
    char why[200];
    if ((env == NULL || env[0] == '\0') && cfg->state_directory[0] == '/' &&
        config_check_state_dir(cfg->state_directory, why, sizeof why) != 0)
        error_add(errs, cfg->state_directory_line, "directory: %s", why);
    qsort(errs->items, (size_t)errs->count, sizeof errs->items[0], cmp_error);
    return errs->count > 0 ? -1 : rc;
}

int config_check_state_dir(const char *dir, char *why, size_t why_len)
{
    struct stat sb;
    if (dir[0] != '/') {
        snprintf(why, why_len, "'%s' is a relative path (give an absolute one)", dir);
        return -1;
    }
    if (stat(dir, &sb) == 0) {
        if (S_ISDIR(sb.st_mode))
            return 0;
        snprintf(why, why_len, "%s exists and is not a directory", dir);
        return -1;
    }
    if (errno != ENOENT) {
        snprintf(why, why_len, "%s: %s", dir, strerror(errno));
        return -1;
    }
    /* Missing: axybd creates it at the first save (one level, like systemd's StateDirectory=),
     * so its parent must exist. */
    char parent[CONFIG_STR];
    snprintf(parent, sizeof parent, "%s", dir);
    char *slash = strrchr(parent, '/');
    while (slash != NULL && slash > parent && slash[1] == '\0') { /* trailing slashes */
        *slash = '\0';
        slash = strrchr(parent, '/');
    }
    if (slash == parent)
        return 0; /* directly under / */
    *slash = '\0';
    if (stat(parent, &sb) != 0 || !S_ISDIR(sb.st_mode)) {
        snprintf(why, why_len, "%s does not exist and neither does its parent %s", dir, parent);
        return -1;
    }
    return 0;
}

size_t config_driver_options(const config_input *in, driver_option *out, size_t max)
{
    size_t n = 0;
    for (int i = 0; i < in->n_options && n < max; i++, n++) {
        out[n].key = in->options[i].key;
        out[n].value = in->options[i].value;
        out[n].line = in->options[i].line;
    }
    return n;
}
