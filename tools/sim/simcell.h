/* axyb simulated cell — the one ground truth behind every simulator (axyb-sim-cell over LCM,
 * axyb-sim-ndi on a pty, axyb-sim-can on CAN frames), so they can stand in for one real cell.
 *
 * A cell is a robot model, BASE (base_in_world) and TOOL (tool_in_flange). The robot moves
 * through a plan of stations: it dwells at each for dwell_s, then moves for move_s to the next.
 * The plan depends only on the seed, so two simulators with the same --truth/--seed describe the
 * same motion at the same time; each keeps its own noise stream. */
#ifndef AXYB_SIMCELL_H
#define AXYB_SIMCELL_H

#include <stddef.h>
#include <stdio.h>
#include <stdint.h>

#include "axyb/axyb.h"
#include "sample.h" /* drivers/sample.h: tracker_sample, joint_sample */

typedef struct simcell_config {
    axyb_robot_model model;        /* default: puma560 */
    axyb_transform base_in_world;  /* default: BASE of eq. (41a), orthonormalised */
    axyb_transform tool_in_flange; /* default: TOOL of eq. (41b), orthonormalised */
    uint64_t seed;
    int stations;           /* default 12 */
    double dwell_s;         /* default 2.0 */
    double move_s;          /* default 1.5 */
    double noise_rot_deg;   /* tracker: U[-a, a] on each Z-Y-Z Euler angle, default 0.01 */
    double noise_pos;       /* tracker: U[-a, a] on each coordinate, default 0.1 (mm) */
    double joint_noise_deg; /* joint readings: U[-a, a], default 0.0 */
    double dropout_prob;    /* per tracker sample: target not visible, default 0.01 */
    int moving_station;     /* index of a station during which the robot creeps (-1 none) */
    /* Extensions (after the original fields; simcell_config_default sets them). */
    double creep_deg_s; /* creep rate of every joint at moving_station, default 1.0 */
    int hidden_station; /* index of a station during which the target is hidden (-1) */
    /* Continuous motion and the tracker's time offset (issue 13). */
    int motion;            /* SIMCELL_MOTION_STATIONS (default) or SIMCELL_MOTION_CONTINUOUS */
    double seconds;        /* continuous: length of the motion, default 60 */
    double time_offset_ms; /* the tracker's stamps are late by this (negative: early), default 0 */
    double jitter_ms;      /* ...plus U[-j, j] per tracker sample, default 0 */
    /* A bump (issue 12's drift watch): from simulated time bump_at_s on (-1: never; latched, so
     * a repeated pass stays bumped) the tracker has moved by D_b = Trans(x,y,z) Rz(rz) Ry(ry)
     * Rx(rx) of bump[] = {x, y, z, rx, ry, rz} (length unit, degrees): it measures D_b^-1 A, so
     * BASE becomes D_b^-1 BASE; and the tool by D_t of tool_bump[]: TOOL becomes TOOL D_t. */
    double bump_at_s;
    double bump[6];
    double tool_bump[6];
} simcell_config;

#define SIMCELL_MOTION_STATIONS   0
#define SIMCELL_MOTION_CONTINUOUS 1

typedef struct simcell simcell;

void simcell_config_default(simcell_config *cfg);
/* Reads base_in_world.matrix and tool_in_flange.matrix from a calibration.json-shaped file. */
int simcell_load_truth(const char *path, simcell_config *cfg, char *err, size_t err_len);

int simcell_create(const simcell_config *cfg, simcell **out, char *err, size_t err_len);
void simcell_destroy(simcell *c);

/* Seconds from start to the end of the last station's dwell (continuous: cfg.seconds). */
double simcell_duration(const simcell *c);
/* Noise-free joint angles at time t (s since start), and with the configured joint noise. */
void simcell_joints_true(const simcell *c, double t, double *q, int *n);
void simcell_joints(simcell *c, double t, int64_t utime, joint_sample *out);
/* Tracker pose A(t) = BASE * FK(q(t)) * TOOL with the configured noise and dropouts.
 * Returns out->visible. */
int simcell_tracker(simcell *c, double t, int64_t utime, tracker_sample *out);

/* Extensions. The station the robot dwells at at time t, or -1 while it moves between two. */
int simcell_station_at(const simcell *c, double t);
/* Noise-free joint angles of station k (0 <= k < stations), model->joints values. */
void simcell_station_joints(const simcell *c, int k, double *q);
/* Noise-free A(t) = BASE * FK(q(t)) * TOOL. Returns 0, or -1 if the model cannot be evaluated. */
int simcell_pose_true(const simcell *c, double t, axyb_transform *A);
/* The tracker sample a host publishes at simulated time t and host time utime when the tracker's
 * clock is off: the pose of the instant t - speed * time_offset (speed: simulated seconds per
 * real second), stamped utime + U[-jitter, jitter] (its own random stream, drawn only when
 * jitter_ms > 0, so the noise of every other sample is the same as without it). With both zero
 * it is simcell_tracker(c, t, utime, out). */
int simcell_tracker_offset(simcell *c, double t, int64_t utime, double speed, tracker_sample *out);

/* D = Trans(x,y,z) Rz(rz) Ry(ry) Rx(rx) of v = {x, y, z, rx, ry, rz} (rx..rz in degrees). */
void simcell_bump_transform(const double v[6], axyb_transform *out);
/* The truth after the bump: BASE' = D_b^-1 BASE, TOOL' = TOOL D_t (cfg's bump and tool_bump). */
void simcell_bumped_truth(const simcell_config *cfg, axyb_transform *base_in_world,
                          axyb_transform *tool_in_flange);
/* 1 once the bump has happened (simcell_tracker saw t >= bump_at_s). */
int simcell_bumped(const simcell *c);
/* Every simulator's log line of the bump, so a log says what a calibration should now converge
 * to: once per cell, on the first call after the bump (the tracker has seen it, or simulated
 * time t has reached bump_at_s: a joints-only simulator never poses the tracker), prints
 * "PROG: bump at T s; the truth is now" and the bumped BASE and TOOL to f (NULL: nothing
 * printed). Returns 1 on that call, else 0. */
int simcell_announce_bump(simcell *c, double t, const char *prog, FILE *f);
/* "  NAME =" and the 3 x 4 of t, as the simulators print a truth. */
void simcell_print_transform(FILE *f, const char *name, const axyb_transform *t);

/* Command-line options of the cell, shared by every simulator (simcell_options.c). A program
 * lists the ones it takes in its getopt table under their names: truth, seed, stations, dwell,
 * move, noise-rot, noise-pos, joint-noise, dropout, moving-station, creep, hidden-station,
 * motion, seconds, time-offset-ms, jitter-ms,
 * bump-at, bump, tool-bump (the last two: six comma-separated numbers x,y,z,rx,ry,rz).
 * simcell_option applies option `name` (without "--") with argument `arg` to cfg (truth: stores
 * arg in *truth, to be read with simcell_load_truth after parsing). Returns 1 if applied, 0 if
 * name is not a cell option (nothing changed), -1 if arg is bad: err then reads
 * "--NAME: 'ARG' is not a number in [LO, HI]" (or an integer / unsigned integer). */
int simcell_option(const char *name, const char *arg, simcell_config *cfg, const char **truth,
                   char *err, size_t err_len);

/* The number parsers behind it, for a simulator's own options: the whole of s must be a number
 * (integer, base 10) in [lo, hi], else -1 with the error text above naming --opt and s. */
int simcell_parse_double(const char *opt, const char *s, double lo, double hi, double *out,
                         char *err, size_t err_len);
int simcell_parse_long(const char *opt, const char *s, long lo, long hi, long *out, char *err,
                       size_t err_len);

/* Groups of those options, for simcell_options_help: it writes their --help lines (22-column
 * layout, defaults from simcell_config_default) for the groups in `which`, in this order. */
#define SIMCELL_OPT_TRUTH         0x01u /* --truth */
#define SIMCELL_OPT_PLAN          0x02u /* --seed --stations --dwell --move */
#define SIMCELL_OPT_TRACKER_NOISE 0x04u /* --noise-rot --noise-pos */
#define SIMCELL_OPT_JOINT_NOISE   0x08u /* --joint-noise */
#define SIMCELL_OPT_DROPOUT       0x10u /* --dropout */
#define SIMCELL_OPT_EVENTS        0x20u /* --moving-station --creep --hidden-station */
#define SIMCELL_OPT_CONTINUOUS    0x40u /* --motion --seconds --time-offset-ms --jitter-ms */
#define SIMCELL_OPT_BUMP          0x80u /* --bump-at --bump --tool-bump */
void simcell_options_help(FILE *f, unsigned which);

#endif
