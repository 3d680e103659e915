/* axybd — configuration (INI via inih).
 *
 * Every problem is reported with its line: unknown sections and keys, bad values, duplicate
 * keys, syntax errors, over-long lines. Keys of the [tracker] and [joints] sections that the
 * daemon does not know are kept, with their lines, as the options of the input's driver when its
 * source is a driver; with `source = lcm` they are errors. */
#ifndef AXYBD_CONFIG_H
#define AXYBD_CONFIG_H

#include <stddef.h>

#include "axyb/fk.h"
#include "axyb/formats.h"
#include "axyb_auth.h"
#include "driver.h"

#define CONFIG_MAX_ERRORS         32
#define CONFIG_MAX_DRIVER_OPTIONS 32
#define CONFIG_STR                256

#define CONFIG_MODE_STATIONS   0
#define CONFIG_MODE_CONTINUOUS 1
#define CONFIG_MODE_BOTH       2

typedef struct config_error {
    int line; /* 1-based; 0 = the file as a whole */
    char message[200];
} config_error;

typedef struct config_errors {
    config_error items[CONFIG_MAX_ERRORS];
    int count;     /* errors kept (at most CONFIG_MAX_ERRORS) */
    int truncated; /* more errors than kept */
} config_errors;

typedef struct config_kv {
    char key[64];
    char value[CONFIG_STR];
    int line;
} config_kv;

typedef struct config_input {
    char source[32];  /* "lcm" or a driver name (driver_find) */
    char channel[64]; /* LCM channel when source = lcm */
    char id[64];      /* tracker: target_id, joints: robot_id; empty = accept any */
    config_kv options[CONFIG_MAX_DRIVER_OPTIONS]; /* driver keys, in file order */
    int n_options;
    int source_line;
} config_input;

typedef struct config {
    char lcm_url[CONFIG_STR]; /* empty = NULL = LCM's default / $LCM_DEFAULT_URL */
    int lcm_url_line;
    char calibration_channel[64];
    char status_channel[64];
    double batch_ms; /* pause between LCM drains while messages keep coming (0 = none) */
    /* Optional: inputs must carry a MAC under this key (axyb_auth.h); loaded by config_load. */
    char lcm_key_file[CONFIG_STR];
    int lcm_key_file_line;
    axyb_auth_key lcm_key; /* valid when lcm_key_file is set and config_load succeeded */

    int queue_capacity;   /* LCM messages queued per input subscription (memory bound) */
    int max_message_size; /* bytes; larger input/command payloads are dropped, not decoded */
    int max_message_size_line;
    /* udpm URLs: bytes of received input the reader thread may hold for the loop (lcmrx.h) */
    int input_buffer_bytes;

    config_input tracker;
    config_input joints;

    char robot_model[32]; /* built-in name, used when robot_model_file is empty */
    int robot_model_line;
    char robot_model_file[CONFIG_STR];
    int robot_model_file_line;
    /* The model options every tool takes (axyb_model_options): a URDF's chain, the data's unit. */
    char robot_base_link[64]; /* empty = the URDF's root */
    char robot_tip_link[64];  /* empty = the URDF's only leaf */
    double robot_length_unit; /* metres per unit of the pose data: 1e-3 (mm, default) or 1 (m) */
    axyb_robot_model model;   /* resolved by config_load (builtin or parsed file) */
    /* model_file as config_load opened it (relative to the config's directory): the source of
     * the calibrated model.urdf of a URDF robot. Empty for a built-in model. */
    char robot_model_path[2 * CONFIG_STR];

    /* [station] */
    double settle_time;     /* s the joints must be still before a pair is taken */
    double joint_still_deg; /* max joint excursion over the window */
    double spread_pos;      /* max tracker position spread (length unit, distance from mean) */
    double spread_rot_deg;  /* max tracker rotation spread (angle from the mean rotation) */
    int min_samples;        /* visible tracker samples needed in the window */
    double max_dropout;     /* max fraction of tracker samples not visible in the window */
    double max_latency;     /* s to wait for the later stream before judging a window */
    double max_future;      /* s a sample timestamp may lead the host clock */
    double max_age;         /* s it may lag it (0 = any); see config_max_age */
    int auto_detect;        /* 1: stations detected automatically; 0: capture by command only */
    int station_mode;       /* CONFIG_MODE_*: stations, continuous motion (issue 13), or both */

    /* [solve] */
    char method[16]; /* axyb_method_name: auto, ml, zhuang, shah, li */
    int method_line;
    int min_pairs;
    int max_pairs;
    double sigma_rot_deg; /* 0 = estimate from the data */
    double sigma_pos;
    int robust;
    int kinematics; /* calibrate the robot's geometry too (axyb/kinematics.h) */
    int kinematics_line;
    int kinematics_min_pairs; /* ... from this many (non-excluded) pairs on */
    int kinematics_min_pairs_line;

    /* [continuous] (station_mode continuous or both; continuous.h) */
    double cont_window_s;         /* seconds of both streams kept */
    double cont_solve_interval_s; /* seconds between two solves */
    double cont_max_rate_hz;      /* samples per second per stream the window is sized for */
    double cont_max_offset_ms;    /* |offset| the cross-correlation searches */
    double cont_pair_spacing_ms;  /* least time between two continuous pairs */
    int cont_dejitter;            /* fit each periodic stream's clock to its stamps (timesync.h) */

    /* [commands] */
    int commands_enabled;
    int commands_enabled_line;
    char command_channel[64];
    /* Required when enabled: commands must be signed with it (loaded by config_load). */
    char command_key_file[CONFIG_STR];
    int command_key_file_line;
    axyb_auth_key command_key;

    /* [state] */
    char state_directory[CONFIG_STR];
    int state_directory_line;

    /* [guidance] (guidance.h) */
    int guidance_enabled;
    char guidance_channel[64];            /* [lcm] guidance_channel */
    char guidance_candidates[CONFIG_STR]; /* as written; empty = sample within the limits */
    int guidance_candidates_line;
    char guidance_candidates_path[2 * CONFIG_STR]; /* resolved against the config's directory */
    int guidance_samples;           /* pool drawn within the limits without candidates */
    int guidance_workspace_samples; /* configurations the predicted std is taken over */
    double guidance_target_std_pos; /* length unit; 0 = none */
    /* [drift] (daemon/drift.h) */
    int drift_enabled;
    double drift_alpha;    /* false-alarm probability per station */
    int drift_consecutive; /* failing stations in a row that raise the alarm */
} config;

/* The defaults (the values daemon/axybd.conf documents). */
void config_default(config *cfg);

/* Parses INI text. Returns 0 when there are no errors, else -1 with errs filled (sorted by
 * line). The robot model is not resolved here (no file access): see config_resolve_model. */
int config_parse(const char *text, size_t len, config *cfg, config_errors *errs);

/* Reads and parses FILE (a regular file: a FIFO or a device is refused without blocking), then
 * resolves the robot model (builtin or model_file, the latter relative to FILE's directory when
 * not absolute), loads the key files ([lcm] key_file, [commands] key_file; relative to FILE's
 * directory likewise) and checks the state directory (config_check_state_dir; not when
 * $STATE_DIRECTORY is set, which replaces it). */
int config_load(const char *path, config *cfg, config_errors *errs);
/* 1 when the LCM inputs are a log: [lcm] url, or $LCM_DEFAULT_URL when it is unset, is
 * file:// (lcm-logplayer's files, axyb-replay). */
int config_lcm_replayed(const config *cfg);
/* [station] max_age as the inputs are judged by it: 0 (any age) for a replay, whose stamps are
 * in the past by design. */
double config_max_age(const config *cfg);
/* The [robot] model options (base_link, tip_link, length_unit); the strings point into cfg. */
void config_model_options(const config *cfg, axyb_model_options *out);

/* A state directory axybd can use: absolute, and an existing directory or one whose parent
 * exists (it is created at the first save). 0, or -1 with why. */
int config_check_state_dir(const char *dir, char *why, size_t why_len);

/* Fills out[] (at most max) with the input's driver options; the pointers refer into in. */
size_t config_driver_options(const config_input *in, driver_option *out, size_t max);

#endif
