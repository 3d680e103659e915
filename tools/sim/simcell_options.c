/* The command-line options of the simulated cell, shared by axyb-sim-cell, axyb-sim-can and
 * axyb-sim-ndi so that the same --truth/--seed/plan means the same thing, with the same ranges
 * and the same error texts, in every simulator. */
#include <errno.h>
#include <inttypes.h>
#include <stdlib.h>
#include <string.h>

#include "simcell.h"

int simcell_parse_double(const char *opt, const char *s, double lo, double hi, double *out,
                         char *err, size_t err_len)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end || !(v >= lo && v <= hi)) {
        snprintf(err, err_len, "--%s: '%s' is not a number in [%g, %g]", opt, s, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

int simcell_parse_long(const char *opt, const char *s, long lo, long hi, long *out, char *err,
                       size_t err_len)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi) {
        snprintf(err, err_len, "--%s: '%s' is not an integer in [%ld, %ld]", opt, s, lo, hi);
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_int(const char *opt, const char *s, long lo, long hi, int *out, char *err,
                     size_t err_len)
{
    long v;
    if (simcell_parse_long(opt, s, lo, hi, &v, err, err_len) != 0)
        return -1;
    *out = (int)v;
    return 0;
}

static int parse_seed(const char *s, uint64_t *out, char *err, size_t err_len)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    /* strtoull accepts "-1" as ULLONG_MAX; a negative seed is a typo, not a wish. */
    if (errno || end == s || *end || s[0] == '-') {
        snprintf(err, err_len, "--seed: '%s' is not an unsigned integer", s);
        return -1;
    }
    *out = v;
    return 0;
}

/* "x,y,z,rx,ry,rz": lengths within +-1e6, angles (degrees) within +-180. */
static int parse_bump(const char *opt, const char *s, double out[6], char *err, size_t err_len)
{
    const char *p = s;
    double v6[6];
    for (int i = 0; i < 6; i++) {
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        double lim = i < 3 ? 1e6 : 180;
        if (errno || end == p || !(v >= -lim && v <= lim) || *end != (i < 5 ? ',' : '\0')) {
            snprintf(err, err_len,
                     "--%s: '%s' is not x,y,z,rx,ry,rz (six numbers; lengths within +-1e6, "
                     "degrees within +-180): item %d",
                     opt, s, i + 1);
            return -1;
        }
        v6[i] = v;
        p = end + 1;
    }
    memcpy(out, v6, sizeof v6);
    return 0;
}

int simcell_option(const char *name, const char *arg, simcell_config *cfg, const char **truth,
                   char *err, size_t err_len)
{
    int rc;
    if (strcmp(name, "truth") == 0) {
        *truth = arg;
        return 1;
    }
    if (strcmp(name, "seed") == 0)
        rc = parse_seed(arg, &cfg->seed, err, err_len);
    else if (strcmp(name, "stations") == 0)
        rc = parse_int(name, arg, 1, 10000, &cfg->stations, err, err_len);
    else if (strcmp(name, "dwell") == 0)
        rc = simcell_parse_double(name, arg, 1e-3, 1e6, &cfg->dwell_s, err, err_len);
    else if (strcmp(name, "move") == 0)
        rc = simcell_parse_double(name, arg, 1e-3, 1e6, &cfg->move_s, err, err_len);
    else if (strcmp(name, "noise-rot") == 0)
        rc = simcell_parse_double(name, arg, 0, 90, &cfg->noise_rot_deg, err, err_len);
    else if (strcmp(name, "noise-pos") == 0)
        rc = simcell_parse_double(name, arg, 0, 1e6, &cfg->noise_pos, err, err_len);
    else if (strcmp(name, "joint-noise") == 0)
        rc = simcell_parse_double(name, arg, 0, 90, &cfg->joint_noise_deg, err, err_len);
    else if (strcmp(name, "dropout") == 0)
        rc = simcell_parse_double(name, arg, 0, 1, &cfg->dropout_prob, err, err_len);
    else if (strcmp(name, "moving-station") == 0)
        rc = parse_int(name, arg, -1, 9999, &cfg->moving_station, err, err_len);
    else if (strcmp(name, "creep") == 0)
        rc = simcell_parse_double(name, arg, -1e3, 1e3, &cfg->creep_deg_s, err, err_len);
    else if (strcmp(name, "hidden-station") == 0)
        rc = parse_int(name, arg, -1, 9999, &cfg->hidden_station, err, err_len);
    else if (strcmp(name, "motion") == 0) {
        rc = 0;
        if (strcmp(arg, "stations") == 0)
            cfg->motion = SIMCELL_MOTION_STATIONS;
        else if (strcmp(arg, "continuous") == 0)
            cfg->motion = SIMCELL_MOTION_CONTINUOUS;
        else {
            snprintf(err, err_len, "--motion: '%s' is neither 'stations' nor 'continuous'", arg);
            rc = -1;
        }
    } else if (strcmp(name, "seconds") == 0)
        rc = simcell_parse_double(name, arg, 1e-3, 1e6, &cfg->seconds, err, err_len);
    else if (strcmp(name, "time-offset-ms") == 0)
        rc = simcell_parse_double(name, arg, -1e4, 1e4, &cfg->time_offset_ms, err, err_len);
    else if (strcmp(name, "jitter-ms") == 0)
        rc = simcell_parse_double(name, arg, 0, 1e3, &cfg->jitter_ms, err, err_len);
    else if (strcmp(name, "bump-at") == 0)
        rc = simcell_parse_double(name, arg, 0, 1e9, &cfg->bump_at_s, err, err_len);
    else if (strcmp(name, "bump") == 0)
        rc = parse_bump(name, arg, cfg->bump, err, err_len);
    else if (strcmp(name, "tool-bump") == 0)
        rc = parse_bump(name, arg, cfg->tool_bump, err, err_len);
    else {
        snprintf(err, err_len, "--%s: not an option of the simulated cell", name);
        return 0;
    }
    return rc == 0 ? 1 : -1;
}

void simcell_options_help(FILE *f, unsigned which)
{
    simcell_config d;
    simcell_config_default(&d);
    if (which & SIMCELL_OPT_TRUTH)
        fprintf(f, "  --truth FILE        BASE and TOOL from a calibration.json-shaped file\n"
                   "                      (base_in_world.matrix, tool_in_flange.matrix, 4x4 "
                   "row-major)\n");
    if (which & SIMCELL_OPT_PLAN)
        fprintf(f,
                "  --seed N            plan and noise seed (default %" PRIu64 ")\n"
                "  --stations K        stations in the plan (default %d)\n"
                "  --dwell S           seconds the robot stands still at a station (default %g)\n"
                "  --move S            seconds of motion between stations (default %g)\n",
                d.seed, d.stations, d.dwell_s, d.move_s);
    if (which & SIMCELL_OPT_TRACKER_NOISE)
        fprintf(f,
                "  --noise-rot DEG     tracker: U[-a,a] on each Z-Y-Z Euler angle (default %g)\n"
                "  --noise-pos MM      tracker: U[-a,a] on each coordinate (default %g)\n",
                d.noise_rot_deg, d.noise_pos);
    if (which & SIMCELL_OPT_JOINT_NOISE)
        fprintf(f, "  --joint-noise DEG   joint readings: U[-a,a] (default %g)\n",
                d.joint_noise_deg);
    if (which & SIMCELL_OPT_DROPOUT)
        fprintf(f,
                "  --dropout P         probability a tracker sample is not visible (default %g)\n",
                d.dropout_prob);
    if (which & SIMCELL_OPT_EVENTS)
        fprintf(f,
                "  --moving-station K  the robot creeps during station K (0-based; default none)\n"
                "  --creep DEG_S       creep rate of every joint at that station (default %g)\n"
                "  --hidden-station K  the target is hidden during station K (default none)\n",
                d.creep_deg_s);
    if (which & SIMCELL_OPT_CONTINUOUS)
        fprintf(f,
                "  --motion M          stations (default: the plan above) or continuous: every\n"
                "                      joint a sum of %d slow sinusoids (periods 6-20 s) inside\n"
                "                      the stations' ranges, never still; --stations, --dwell,\n"
                "                      --move and the events do not apply\n"
                "  --seconds S         continuous: seconds of motion (default %g), then exit\n"
                "  --time-offset-ms D  the tracker's stamps are D ms late (negative: early): the\n"
                "                      pose stamped u is the cell at u - D (default %g)\n"
                "  --jitter-ms J       plus U[-J,J] ms on each tracker stamp (default %g)\n",
                3, d.seconds, d.time_offset_ms, d.jitter_ms);
    if (which & SIMCELL_OPT_BUMP)
        fprintf(f, "  --bump-at S         simulated time of the bump (--bump, --tool-bump)\n"
                   "  --bump X,Y,Z,RX,RY,RZ  the tracker moves by D = Trans(X,Y,Z) Rz(RZ) Ry(RY)\n"
                   "                      Rx(RX) (mm, deg): it measures D^-1 A, BASE becomes\n"
                   "                      D^-1 BASE\n"
                   "  --tool-bump X,Y,Z,RX,RY,RZ  the tool moves: TOOL becomes TOOL D\n");
}
