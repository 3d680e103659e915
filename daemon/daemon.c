/* axybd — the daemon proper (see daemon.h). One main thread (the udpm input reader thread of
 * lcmrx.c only fills a buffer; see lcmlink.c); nothing here blocks: the input descriptor is
 * drained without waiting (lcmrx_handle, or lcm_handle_timeout(lcm, 0)), drivers are called only
 * when their descriptor is readable or their deadline passed, and the single timerfd is armed to
 * the earliest of the status tick, the watchdog ping and the drivers' deadlines. */
#include "daemon.h"

#include <errno.h>
#include <malloc.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "axyb/formats.h"
#include "axybd_internal.h"

#define STATUS_PERIOD_US 1000000
#define SILENCE_US       1000000 /* no input this long: tell the station (station_on_silence) */

void daemon_log(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

void daemon_set_error(axybd *d, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(d->last_error, sizeof d->last_error, fmt, ap);
    va_end(ap);
    d->last_error_src = ERR_OTHER;
    daemon_log("%s", d->last_error);
}

/* The condition behind last_error (src) is gone: clear it if nothing else has set it since. */
void daemon_clear_error(axybd *d, int src, const char *why)
{
    if (d->last_error_src == src && d->last_error[0] != '\0') {
        daemon_log("%s: cleared \"%s\"", why, d->last_error);
        d->last_error[0] = '\0';
        d->last_error_src = ERR_OTHER;
    }
}

void daemon_station_params(const config *c, station_params *p)
{
    p->settle_s = c->settle_time;
    p->joint_still_rad = c->joint_still_deg * M_PI / 180.0;
    p->spread_pos = c->spread_pos;
    p->spread_rot_rad = c->spread_rot_deg * M_PI / 180.0;
    p->min_samples = c->min_samples;
    p->max_dropout = c->max_dropout;
    p->max_latency_s = c->max_latency;
    p->max_future_s = c->max_future;
    p->max_age_s = config_max_age(c);
    p->auto_detect = c->auto_detect;
}

/* ---- solve, publish, persist --------------------------------------------------------- */

static void save_pairs(axybd *d, int restart)
{
    char msg[512];
    if ((restart ? store_save_restart(d->store, msg, sizeof msg)
                 : store_save(d->store, msg, sizeof msg)) != 0) {
        d->save_failed |= 1;
        daemon_set_error(d, "saving pairs: %s", msg);
        d->last_error_src = ERR_SAVE;
    } else {
        d->save_failed &= ~1;
        if (d->save_failed == 0)
            daemon_clear_error(d, ERR_SAVE, "pairs saved again");
    }
}

void daemon_save_pairs(axybd *d)
{
    save_pairs(d, 0);
}

void daemon_save_pairs_restart(axybd *d)
{
    save_pairs(d, 1);
}

void daemon_save_calibration(axybd *d)
{
    /* One calibration.json: the continuous solve's once there is one (see daemon_continuous),
     * with the drift watch's re-calibration note. */
    char *json = drift_json(d, d->cont && continuous_good(d->cont) ? continuous_json(d->cont)
                                                                   : policy_json(d->pol));
    if (json == NULL)
        return;
    char msg[512];
    if (store_write_file(d->state_dir, "calibration.json", json, strlen(json), 0, msg,
                         sizeof msg) != 0) {
        d->save_failed |= 2;
        daemon_set_error(d, "saving calibration: %s", msg);
        d->last_error_src = ERR_SAVE;
    } else {
        d->save_failed &= ~2;
        drift_on_saved(d);
        if (d->save_failed == 0)
            daemon_clear_error(d, ERR_SAVE, "calibration saved again");
    }
    free(json);
}

/* How the continuous solve took a stream's stamps (timesync.h, step 0), for the log. */
static const char *clock_word(axyb_clock_state s)
{
    switch (s) {
    case AXYB_CLOCK_FITTED:
        return "fitted to its clock";
    case AXYB_CLOCK_IRREGULAR:
        return "as given, not periodic";
    case AXYB_CLOCK_REJECTED:
        return "as given, fit better than the clock's";
    case AXYB_CLOCK_SHORT:
        return "as given, too few";
    default:
        return "as given";
    }
}

/* One calibrated model file, atomically like the other state files; 0 or -1 (last_error set). */
static int save_model_file(axybd *d, const char *name, char *text, const char *why)
{
    char msg[512];
    int rc = -1;
    if (text == NULL)
        daemon_set_error(d, "saving %s: %s", name, why);
    else if (store_write_file(d->state_dir, name, text, strlen(text), 0, msg, sizeof msg) != 0)
        daemon_set_error(d, "saving %s: %s", name, msg);
    else
        rc = 0;
    free(text);
    return rc;
}

/* A published calibration that is BASE/TOOL only (fewer than kinematics_min_pairs pairs, a
 * failed kinematic solve, kinematics off): its BASE and TOOL are of the nominal [robot] model, and
 * a calibrated model.ini / model.urdf of an earlier solve beside calibration.json would pair with
 * them into predictions off by the robot's geometry error. It is kept as NAME.stale instead (an
 * older .stale is replaced: it is an output, the pairs it came from are kept). 0 or -1. */
static int set_aside_model(axybd *d)
{
    static const char *const names[] = {"model.ini", "model.urdf"};
    int rc = 0;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; ++i) {
        char from[4200], to[4208];
        snprintf(from, sizeof from, "%s/%s", d->state_dir, names[i]);
        snprintf(to, sizeof to, "%s.stale", from);
        if (access(from, F_OK) != 0)
            continue;
        if (rename(from, to) != 0) {
            daemon_set_error(d, "setting aside %s: %s (it is not of calibration.json)", from,
                             strerror(errno));
            rc = -1;
        } else {
            daemon_log("%s set aside as %s.stale: the calibration is BASE/TOOL of the nominal "
                       "[robot] model",
                       names[i], names[i]);
        }
    }
    return rc;
}

/* After a kinematic solve: the calibrated model as model.ini (a DH robot: the INI model format,
 * lengths in the pose data's unit) or model.urdf (a URDF robot: its model_file with the chain's
 * joint origins calibrated). They are outputs for other tools (axyb-predict --model); the
 * daemon itself always starts from the nominal [robot] model (daemon/README.md). After any other
 * solve, they are set aside (set_aside_model): the state directory never holds a model.ini that
 * calibration.json's BASE and TOOL are not of. */
void daemon_save_model(axybd *d)
{
    policy_result r;
    policy_get_result(d->pol, &r);
    if (r.outcome != POLICY_SOLVED)
        return;
    if (r.kin == NULL) {
        if (set_aside_model(d) != 0) {
            d->save_failed |= 4;
            d->last_error_src = ERR_SAVE;
        } else if (d->save_failed & 4) {
            d->save_failed &= ~4;
            if (d->save_failed == 0)
                daemon_clear_error(d, ERR_SAVE, "model files in order again");
        }
        return;
    }
    axyb_error e;
    memset(&e, 0, sizeof e);
    int rc;
    if (r.kin->model.convention == AXYB_CHAIN_URDF) {
        size_t len = 0;
        char msg[512];
        char *src = NULL;
        const char *slash = strrchr(d->cfg.robot_model_path, '/');
        if (slash != NULL) {
            char dir[sizeof d->cfg.robot_model_path];
            snprintf(dir, sizeof dir, "%.*s", (int)(slash - d->cfg.robot_model_path),
                     d->cfg.robot_model_path);
            src = store_read_file(dir, slash + 1, &len, msg, sizeof msg);
        } else {
            snprintf(msg, sizeof msg, "no model_file to calibrate");
        }
        if (src == NULL) {
            /* msg names the file (store_read_file), empty when it is gone */
            rc = save_model_file(d, "model.urdf", NULL,
                                 msg[0] ? msg : "the source URDF (model_file) is gone");
        } else {
            axyb_model_options mo;
            config_model_options(&d->cfg, &mo);
            char *out = axyb_urdf_write_calibrated(src, len, &mo, &r.kin->model, &e);
            rc = save_model_file(d, "model.urdf", out, e.message);
            free(src);
        }
    } else {
        char *out = axyb_model_write_ini(&r.kin->model, d->cfg.robot_length_unit, &e);
        rc = save_model_file(d, "model.ini", out, e.message);
    }
    if (rc != 0) {
        d->save_failed |= 4;
        d->last_error_src = ERR_SAVE;
    } else {
        d->save_failed &= ~4;
        if (d->save_failed == 0)
            daemon_clear_error(d, ERR_SAVE, "model saved again");
    }
}

/* Publishes first, then persists: the fsyncs of the state files take longer than the solve,
 * and the pair itself is saved right after (daemon_save_pairs) either way. */
void daemon_solve(axybd *d, int force_publish)
{
    char msg[512];
    int64_t t0 = loop_mono_us();
    policy_outcome o = policy_run(d->pol, d->store, msg, sizeof msg);
    double ms = (loop_mono_us() - t0) / 1e3;
    if (o == POLICY_SOLVED) {
        d->guide_after_reset = 0; /* the good solve is of the pairs since */
        drift_on_solved(d);
        publish_calibration(d);
        daemon_log("%s (%.1f ms)", msg, ms);
        policy_result r;
        policy_get_result(d->pol, &r);
        if (r.kin_failed) { /* the BASE/TOOL solve stands; say why the kinematic one did not */
            daemon_set_error(d, "%s", r.diagnostics);
            d->last_error_src = ERR_KIN;
        } else if (r.kin != NULL) {
            /* This run's kinematic solve succeeded (kin is the good solve's, and this run's
             * solve is the good one): an earlier failure of it no longer holds. */
            daemon_clear_error(d, ERR_KIN, "kinematic calibration solved");
        }
        daemon_save_calibration(d);
        daemon_save_model(d);
    } else if (o == POLICY_NOT_READY) {
        daemon_log("%s", msg);
        if (force_publish)
            publish_calibration(d);
    } else {
        daemon_log("%s (%.1f ms)", msg, ms);
        snprintf(d->last_error, sizeof d->last_error, "%s", msg);
        publish_calibration(d);
    }
    daemon_guide(d);
}

void daemon_guide(axybd *d)
{
    if (d->gd == NULL || !guidance_enabled(d->gd))
        return;
    policy_result r;
    policy_get_result(d->pol, &r);
    if (d->guide_after_reset)
        r.calibrated = 0; /* its solve is of the archived pairs: guide the new ones from scratch */
    int64_t t0 = loop_mono_us();
    guidance_update(d->gd, &r, d->store, &d->gr);
    double ms = (loop_mono_us() - t0) / 1e3;
    publish_guidance(d);
    daemon_log("guidance (%.1f ms): %s", ms, d->gr.text);
}

/* ---- samples and stations ------------------------------------------------------------ */

void daemon_drain_station(axybd *d)
{
    station_event ev;
    while (station_next_event(d->st, &ev)) {
        if (ev.kind == STATION_EVENT_REJECTED) {
            daemon_log("station rejected%s: %s", ev.by_command ? " (capture command)" : "",
                       ev.message);
            continue;
        }
        int dropped = store_add(d->store, &ev.pair);
        const station_pair *p = &ev.pair;
        daemon_log("pair %d%s: %d tracker samples (%d visible), %d joint samples, spread %.3g / "
                   "%.4f deg%s",
                   store_count(d->store), ev.by_command ? " (capture command)" : "",
                   p->tracker_samples, p->tracker_visible, p->joint_samples, p->spread_pos,
                   p->spread_rot * 180 / M_PI, dropped ? "; store full, oldest pair dropped" : "");
        drift_after_pair(d);
        daemon_solve(d, 0);
        daemon_save_pairs(d);
    }
}

/* The host time a sample is judged at (max_future, max_age, its lead): when its LCM message was
 * received (the udpm reader thread's clock), so samples that waited out a stalled loop are not
 * taken for stale; read per sample otherwise (vDSO, tens of ns: a time taken once per pass
 * would be older than samples stamped during a long drain, which max_future = 0 would then
 * drop). A replay's receive times are the log's: the present is used instead, as before. */
static int64_t sample_time(axybd *d)
{
    int64_t at = d->replay ? 0 : inputs_received_us(d->in);
    return at > 0 ? at : loop_real_us();
}

/* The clocks are read per sample (vDSO, tens of ns): a time taken once per pass would be older
 * than samples stamped during a long drain, which max_future = 0 would then drop. */
void daemon_on_tracker(void *user, const tracker_sample *s)
{
    axybd *d = user;
    d->tracker_count++;
    d->tracker_last_mono = loop_mono_us();
    int64_t now = sample_time(d); /* one clock for both paths: they judge the sample alike */
    if (d->cont)
        continuous_add_tracker(d->cont, s, now);
    if (d->cfg.station_mode == CONFIG_MODE_CONTINUOUS)
        return;
    station_add_tracker(d->st, s, now);
    if (station_has_event(d->st))
        daemon_drain_station(d);
}

void daemon_on_joints(void *user, const joint_sample *s)
{
    axybd *d = user;
    d->joints_count++;
    d->joints_last_mono = loop_mono_us();
    int64_t now = sample_time(d);
    if (d->cont)
        continuous_add_joints(d->cont, s, now);
    if (d->cfg.station_mode == CONFIG_MODE_CONTINUOUS)
        return;
    station_add_joints(d->st, s, now);
    if (station_has_event(d->st))
        daemon_drain_station(d);
}

/* ---- continuous motion ---------------------------------------------------------------- */

int daemon_continuous_setup(axybd *d)
{
    char err[256];
    if (d->cfg.station_mode == CONFIG_MODE_STATIONS) {
        continuous_destroy(d->cont);
        d->cont = NULL;
        return 0;
    }
    if (d->cont)
        return continuous_configure(d->cont, &d->cfg, err, sizeof err) == 0
                   ? 0
                   : (daemon_set_error(d, "%s", err), -1);
    d->cont = continuous_create(&d->cfg, err, sizeof err);
    if (d->cont == NULL) {
        daemon_set_error(d, "%s", err);
        return -1;
    }
    return 0;
}

/* The solve runs on continuous.c's worker; the loop only copies the window (copy_ms, logged
 * with every result) and publishes. The published calibration is the continuous solve's once
 * it has one, in mode both too (publish.c): it rests on thousands of pairs against a station's
 * one each, and one channel must not alternate between two answers. */
void daemon_continuous(axybd *d, int64_t now)
{
    continuous_tick(d->cont, now);
    const continuous_result *r = &d->cont_taken; /* 24 KB of residuals: not on the stack */
    if (!continuous_take(d->cont, &d->cont_taken))
        return;
    if (r->masked > 0) {
        /* A second publisher was on an input: the solve went on without the times it touched. */
        continuous_stats cs;
        continuous_get_stats(d->cont, &cs);
        daemon_set_error(d,
                         "continuous: interleaved sources: %zu tracker samples (%.1f s in %zu "
                         "span%s) of the window left out of the pairs; last: %s",
                         r->masked, r->masked_s, r->spans, r->spans == 1 ? "" : "s",
                         cs.last_interleaved);
    }
    if (r->status != AXYB_OK) {
        daemon_log("continuous: no solve from %zu tracker / %zu joint samples (%.1f s): %s "
                   "(%.0f ms)",
                   r->tracker_samples, r->joint_samples, r->window_s, r->message, r->solve_ms);
        return;
    }
    char left[64] = "";
    if (r->masked > 0)
        snprintf(left, sizeof left, "; %zu left out: interleaved sources", r->masked);
    daemon_log("continuous: tracker late %.3f ms (std %.3f, coarse %.2f), %zu pairs (%zu "
               "outliers, spacing %g ms) from %zu tracker / %zu joint samples (%.1f s%s), rms %.3g "
               "/ %.4f deg; "
               "solve %.0f ms (cpu %.0f ms) on the worker, window copy %.2f ms on the loop; "
               "stamps: tracker %s (jitter rms %.0f us), joints %s (%.0f us)",
               r->r.tracker_late_ms, r->r.std_ms, r->r.coarse_ms, r->r.pairs, r->outliers,
               r->r.spacing_ms, r->tracker_samples, r->joint_samples, r->window_s, left,
               r->r.result.rms_position, r->r.result.rms_rotation * 180 / M_PI, r->solve_ms,
               r->cpu_ms, r->copy_ms, clock_word(r->r.tracker_clock.state),
               r->r.tracker_clock.residual_rms_us, clock_word(r->r.joints_clock.state),
               r->r.joints_clock.residual_rms_us);
    publish_calibration(d);
    daemon_save_calibration(d);
}

/* ---- the loop ------------------------------------------------------------------------- */

static void arm_timer(axybd *d)
{
    int64_t t = d->status_next;
    if (d->ping_period && d->ping_next < t)
        t = d->ping_next;
    int64_t dl = inputs_next_deadline(d->in);
    if (dl >= 0 && dl < t)
        t = dl;
    if (!d->lcm_watched && d->lcm_fd >= 0 && d->lcm_resume < t)
        t = d->lcm_resume;
    if (t == d->armed)
        return; /* unchanged and not yet expired: no timerfd_settime */
    loop_arm(d->lp, t);
    d->armed = t;
}

/* With no input at all, a station in progress would wait for the next sample forever: its
 * still period and a window waiting for the tracker are judged by the host clock instead.
 * LCM is drained first, so that messages queued while the loop was busy (or stalled) count as
 * the input they are. Not for a replay, whose samples are not paced by the host clock. */
static void check_silence(axybd *d, int64_t now)
{
    if (d->replay || d->lcm == NULL)
        return;
    if (lcmlink_handle(d) >= LCM_DRAIN_MAX)
        return; /* more queued: not silent */
    now = loop_mono_us();
    int64_t last =
        d->joints_last_mono > d->tracker_last_mono ? d->joints_last_mono : d->tracker_last_mono;
    if (last == 0 || now - last < SILENCE_US)
        return;
    station_on_silence(d->st, (now - last) / 1e6);
    if (station_has_event(d->st))
        daemon_drain_station(d);
}

static void stall(axybd *d)
{
    if (d->stall_ms <= 0) {
        daemon_log(
            "SIGUSR1 ignored (set AXYBD_DEBUG_STALL_MS to make it stall the loop for tests)");
        return;
    }
    daemon_log("debug: stalling the loop for %ld ms", d->stall_ms);
    struct timespec ts = {d->stall_ms / 1000, (d->stall_ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR) {
    }
}

static void run_loop(axybd *d)
{
    while (d->running) {
        lcmlink_watch_drivers(d);
        arm_timer(d);
        loop_event ev[16];
        int n = loop_wait(d->lp, ev, 16, -1);
        if (n < 0) {
            daemon_set_error(d, "epoll_wait: %s", strerror(errno));
            d->exit_code = 1;
            break;
        }
        int64_t now = loop_mono_us();
        for (int i = 0; i < n && d->running; i++) {
            if (ev[i].kind == LOOP_SIGNAL) {
                if (ev[i].signo == SIGTERM || ev[i].signo == SIGINT) {
                    daemon_log("%s: exiting", ev[i].signo == SIGTERM ? "SIGTERM" : "SIGINT");
                    d->running = 0;
                } else if (ev[i].signo == SIGHUP) {
                    reload_apply(d);
                } else if (ev[i].signo == SIGUSR1) {
                    stall(d);
                }
            } else if (ev[i].kind == LOOP_TIMER) {
                d->armed = -2; /* expired and read: the next arm_timer must set it again */
                inputs_on_timer(d->in, now);
            } else if (ev[i].fd == d->lcm_fd) {
                if (d->lcm_watched)
                    lcmlink_drain(d);
            } else {
                inputs_on_readable(d->in, ev[i].fd, now);
            }
        }
        if (d->running && !d->lcm_watched && d->lcm_fd >= 0 && loop_mono_us() >= d->lcm_resume)
            lcmlink_drain(d); /* the batching pause is over */
        now = loop_mono_us();
        if (d->cont)
            daemon_continuous(d, now);
        if (now >= d->status_next) {
            check_silence(d, now);
            /* check_silence drained the inputs: the rates' interval ends after that drain. */
            now = loop_mono_us();
            publish_status(d, now);
            d->status_next = now + STATUS_PERIOD_US;
        }
        /* The ping comes from the loop itself, after a pass over its events: a loop that is
         * stuck (or stopped) sends none and systemd's watchdog fires. */
        if (d->ping_period && now >= d->ping_next && d->lcm_errors < LCM_ERROR_LIMIT) {
            notify_send(d->nt, "WATCHDOG=1");
            d->ping_next = now + (int64_t)d->ping_period;
        }
    }
}

int daemon_run(const char *config_path)
{
    axybd *d = calloc(1, sizeof *d);
    config_errors *errs = malloc(sizeof *errs);
    if (d == NULL || errs == NULL) {
        daemon_log("out of memory");
        free(d);
        free(errs);
        return 1;
    }
    int rc = 1;
    d->lcm_fd = d->drv_fds[0] = d->drv_fds[1] = -1;
    d->armed = -2;
    d->started_real = loop_real_us();
    snprintf(d->config_path, sizeof d->config_path, "%s", config_path);
    if (config_load(config_path, &d->cfg, errs) != 0) {
        reload_log_config_errors(config_path, errs);
        free(errs);
        free(d);
        return 2;
    }
    free(errs);
    /* Large blocks (LCM's reassembled messages, up to 16 MB) come from mmap and go back to the
     * kernel when freed: glibc's default raises this threshold after the first such free, and
     * a flood then leaves its peak in the heap for good. */
    mallopt(M_MMAP_THRESHOLD, 64 * 1024);
    const char *stall_env = getenv("AXYBD_DEBUG_STALL_MS");
    d->stall_ms = stall_env ? strtol(stall_env, NULL, 10) : 0;

    char err[512];
    d->nt = notify_open(err, sizeof err);
    if (d->nt && err[0])
        daemon_log("%s", err);
    d->lp = loop_create(err, sizeof err);
    d->pol = policy_create();
    d->gd = guidance_create();
    station_params sp;
    daemon_station_params(&d->cfg, &sp);
    d->st = station_create(&sp);
    reload_state_dir(d);
    d->store = store_create(d->state_dir, d->cfg.max_pairs);
    if (d->nt == NULL || d->lp == NULL || d->pol == NULL || d->st == NULL || d->store == NULL ||
        d->gd == NULL) {
        daemon_log("setup failed: %s", d->lp == NULL ? err : "out of memory");
        goto out;
    }
    if (policy_configure(d->pol, &d->cfg, err, sizeof err) != 0) {
        int line = policy_error_line(&d->cfg, err);
        if (line > 0)
            daemon_log("%s:%d: %s", config_path, line, err);
        else
            daemon_log("%s: %s", config_path, err);
        rc = 2;
        goto out;
    }
    if (guidance_configure(d->gd, &d->cfg, err, sizeof err) != 0) {
        daemon_log("%s: %s", config_path, err);
        rc = 2;
        goto out;
    }
    char why[300];
    if (getenv("STATE_DIRECTORY") != NULL &&
        config_check_state_dir(d->state_dir, why, sizeof why)) {
        daemon_log("STATE_DIRECTORY: %s", why);
        rc = 2;
        goto out;
    }
    if (reload_restore(d) != 0 || daemon_continuous_setup(d) != 0)
        goto out;
    if (lcmlink_open(d) != 0)
        goto out;
    d->running = 1;
    int64_t now = loop_mono_us();
    d->status_last_mono = now;
    d->status_next = now;
    d->ping_period = notify_watchdog_usec(d->nt) / 2;
    d->ping_next = now;
    daemon_log("axybd ready: robot %s (%d joints), method %s, state %s", d->cfg.model.name,
               d->cfg.model.joints, d->cfg.method, d->state_dir);
    char ready[160];
    snprintf(ready, sizeof ready, "READY=1\nSTATUS=%s, %d pairs",
             policy_calibrated(d->pol) ? "calibrated" : "waiting", store_count(d->store));
    notify_send(d->nt, ready);
    if (store_count(d->store) > 0)
        daemon_solve(d, 0); /* a restart republishes what the kept pairs give */
    else if (policy_calibrated(d->pol))
        publish_calibration(d);
    if (store_count(d->store) == 0)
        daemon_guide(d); /* what to do first */
    run_loop(d);
    rc = d->exit_code;
    notify_send(d->nt, "STOPPING=1");
    daemon_save_pairs(d); /* already saved at each pair; a last save costs nothing */
out:
    continuous_destroy(d->cont);
    lcmlink_close(d);
    store_destroy(d->store);
    station_destroy(d->st);
    policy_destroy(d->pol);
    guidance_destroy(d->gd);
    loop_destroy(d->lp);
    notify_close(d->nt);
    publish_close(d);
    free(d);
    return rc;
}
