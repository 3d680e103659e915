/* axybd — the daemon's shared state (struct axybd) and the functions its parts call across
 * files. Private to daemon.c, publish.c, commands.c, lcmlink.c, reload.c and drift.c; the unit
 * tests and main.c use daemon.h and the modules' own headers. */
#ifndef AXYBD_INTERNAL_H
#define AXYBD_INTERNAL_H

#include <stdint.h>

#include <lcm/lcm.h>

#include "axyb_auth.h"
#include "config.h"
#include "continuous.h"
#include "guidance.h"
#include "drift.h"
#include "inputs.h"
#include "lcmrx.h"
#include "loop.h"
#include "notify.h"
#include "policy.h"
#include "station.h"
#include "store.h"

#define LCM_DRAIN_MAX   1000 /* messages handled per wake-up before the loop looks elsewhere */
#define LCM_ERROR_LIMIT 10   /* consecutive lcm_handle failures: the loop is not healthy */
/* A command is obeyed within this much of its utime (either way), and once. */
#define COMMAND_WINDOW_US 5000000
#define COMMANDS_SEEN     64 /* commands remembered against replays (within the window) */

typedef struct seen_command {
    int64_t utime;
    uint8_t mac[AXYB_AUTH_MAC_BYTES];
} seen_command;

/* What set last_error: a save failure, an LCM failure or a failed kinematic solve is cleared
 * once the condition is gone (a later save succeeds, LCM delivers again, a later kinematic
 * solve succeeds); anything else stays until the next problem. */
enum { ERR_OTHER = 0, ERR_SAVE = 1, ERR_LCM = 2, ERR_KIN = 3 };

typedef struct axybd {
    char config_path[4096];
    config cfg;
    char state_dir[4096];

    lcm_t *lcm;      /* publishes; with a udpm URL it subscribes to nothing (see lcmlink.c) */
    lcmrx *rx;       /* udpm: the inputs' and commands' reader thread; NULL for other providers */
    int lcm_fd;      /* the descriptor the loop polls for input: lcmrx's eventfd, or liblcm's */
    int lcm_watched; /* lcm_fd is in the epoll set (not during a batching pause) */
    int64_t lcm_resume; /* end of the batching pause (CLOCK_MONOTONIC us) */
    int drain_busiest;  /* most messages one input had in the last drain */
    int64_t armed;      /* the timerfd's deadline as last set; -2 = unknown (it fired) */
    lcm_subscription_t *cmd_sub;
    inputs *in;
    int drv_fds[2];
    station *st;
    store *store;
    policy *pol;
    guidance *gd;
    guidance_report gr;    /* the last guidance published (status carries its figures) */
    int guide_after_reset; /* RESET: the policy's good solve is of the archived pairs */
    notify *nt;
    loop *lp;
    continuous *cont;             /* [station] mode continuous or both, else NULL */
    continuous_result cont_taken; /* the last result daemon_continuous took */

    int running;
    int exit_code;
    int lcm_errors; /* consecutive */
    int replay;     /* the LCM URL is file://: a log is the input, publishing has nowhere to go */
    uint64_t undecodable_commands;
    uint64_t refused_commands; /* unsigned, badly signed, stale, future, replayed */
    int64_t refused_logged_mono;
    seen_command seen[COMMANDS_SEEN];
    int n_seen;
    int64_t started_real; /* commands stamped before this start are replays across a restart */
    uint64_t logged_interleaved;   /* interleaved samples at the last log line about them */
    uint64_t logged_stale;         /* samples dropped by max_age at the last line about them */
    uint64_t logged_auth;          /* unauthenticated inputs at the last log line about them */
    int64_t dropped_samples_extra; /* samples dropped outside the station (none so far) */

    /* rates and ages */
    uint64_t tracker_count, joints_count; /* valid samples since the last status */
    int64_t tracker_last_mono, joints_last_mono;
    int64_t status_last_mono, status_next, ping_next;
    uint64_t ping_period;
    char last_error[512];
    int last_error_src; /* what set last_error: ERR_OTHER, or a condition that clears it */
    char notified_status[128];
    inputs_counters logged; /* counters at the last log line about bad input */
    int save_failed;

    int64_t logged_oversize, logged_queue_full; /* at the last log line about a flood */
    uint64_t oversize_commands;

    /* The calibration message's residual arrays (publish.c). */
    double *msg_res_pos, *msg_res_rot;
    int8_t *msg_outlier;
    size_t msg_cap;

    drift_watch drift; /* drift.c */

    /* debug: SIGUSR1 stalls the loop this long when AXYBD_DEBUG_STALL_MS is set */
    long stall_ms;
} axybd;

/* ---- daemon.c: logging, last_error, and the wiring samples -> station -> store -> policy ->
 * publish/persist */
void daemon_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Sets last_error (source ERR_OTHER) and logs it. */
void daemon_set_error(axybd *d, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* The condition behind last_error (src) is gone: clears it if nothing else has set it since. */
void daemon_clear_error(axybd *d, int src, const char *why);
void daemon_station_params(const config *c, station_params *p);
void daemon_save_pairs(axybd *d);
/* pairs.json as the start of a new history (after RESET: the archived pairs are not kept as
 * pairs.json.bak, which a corrupt pairs.json would fall back to). */
void daemon_save_pairs_restart(axybd *d);
void daemon_save_calibration(axybd *d);
/* After a kinematic solve: $STATE_DIRECTORY/model.ini (DH robot) or model.urdf (URDF robot). */
void daemon_save_model(axybd *d);
/* Runs the policy; publishes (and persists) what it gives. force_publish: publish even when not
 * ready (a command asked). */
void daemon_solve(axybd *d, int force_publish);
/* Takes the station's queued events: pairs into the store (then solve and save), rejections logged.
 */
void daemon_drain_station(axybd *d);
void daemon_on_tracker(void *user, const tracker_sample *s); /* inputs_callbacks */
void daemon_on_joints(void *user, const joint_sample *s);
/* [station] mode continuous/both: (re)creates or drops d->cont for d->cfg. 0 or -1 (logged). */
int daemon_continuous_setup(axybd *d);
/* From the loop: starts a continuous solve when due, publishes one that has finished. */
void daemon_continuous(axybd *d, int64_t now);

/* Recomputes the guidance from the policy's result and publishes it (when [guidance] is on). */
void daemon_guide(axybd *d);

/* ---- publish.c */
/* The policy's last run as axyb_calibration_t on [lcm] calibration_channel. */
void publish_calibration(axybd *d);
void publish_close(axybd *d); /* frees the message buffers */
/* d->gr as axyb_guidance_t on [lcm] guidance_channel. */
void publish_guidance(axybd *d);
/* The status message, its log lines about bad input and floods, and the systemd STATUS. */
void publish_status(axybd *d, int64_t now);

/* ---- commands.c: the lcm_subscribe handler of [commands] channel */
void commands_on_message(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

/* ---- lcmlink.c */
/* lcm_create, the inputs, the command subscription, the descriptor watched. 0, or -1 with
 * last_error set. */
int lcmlink_open(axybd *d);
void lcmlink_close(axybd *d);
/* Watches the drivers' current descriptors (they change across reconnects). */
void lcmlink_watch_drivers(axybd *d);
/* Handles what LCM has queued (at most LCM_DRAIN_MAX messages); returns how many. */
int lcmlink_handle(axybd *d);
/* lcmlink_handle, then the batching pause: whether the descriptor stays watched. */
void lcmlink_drain(axybd *d);

/* ---- reload.c */
void reload_log_config_errors(const char *path, const config_errors *errs);
/* $STATE_DIRECTORY (its first entry), else [state] directory. */
void reload_state_dir(axybd *d);
/* Pairs and calibration from the state directory at start. 0, or -1: do not start. */
int reload_restore(axybd *d);
/* SIGHUP: the configuration again; on errors the running one stays. */
void reload_apply(axybd *d);

#endif
