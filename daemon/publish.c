/* axybd — publishing: the calibration message (axyb_calibration_t) and the status message
 * (axyb_daemon_status_t, once a second, with its log lines and the systemd STATUS). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "axyb/kinematics.h"
#include "axyb/transform.h"
#include "axyb_calibration_t.h"
#include "axyb_daemon_status_t.h"
#include "axyb_guidance_t.h"
#include "axybd_internal.h"

static void pose_of(const axyb_transform *t, axyb_pose_t *out)
{
    axyb_quat q;
    axyb_quat_from_matrix(t->R, &q);
    memcpy(out->position, t->t, sizeof out->position);
    out->orientation[0] = q.w;
    out->orientation[1] = q.x;
    out->orientation[2] = q.y;
    out->orientation[3] = q.z;
}

/* The residual arrays of the message hold n entries; 0 or -1 (out of memory). */
static int reserve(axybd *d, size_t n)
{
    if (n <= d->msg_cap)
        return 0;
    size_t cap = n < 16 ? 16 : n * 2;
    double *a = realloc(d->msg_res_pos, cap * sizeof *a);
    if (a)
        d->msg_res_pos = a;
    double *b = realloc(d->msg_res_rot, cap * sizeof *b);
    if (b)
        d->msg_res_rot = b;
    int8_t *o = realloc(d->msg_outlier, cap * sizeof *o);
    if (o)
        d->msg_outlier = o;
    if (!a || !b || !o)
        return -1;
    d->msg_cap = cap;
    return 0;
}

/* The kinematic parameters' arrays of the message (publish_calibration's stack). */
typedef struct kin_arrays {
    int16_t joint[AXYB_KIN_MAX_PARAMS];
    char *name[AXYB_KIN_MAX_PARAMS];
    double nominal[AXYB_KIN_MAX_PARAMS], estimate[AXYB_KIN_MAX_PARAMS], std[AXYB_KIN_MAX_PARAMS];
    int8_t identified[AXYB_KIN_MAX_PARAMS];
} kin_arrays;

/* The good solve's kinematic calibration into the message: every parameter in libaxyb's order
 * (BASE and TOOL included), the names pointing into the policy's result. */
static void kinematic_fields(const axyb_kin_result *k, kin_arrays *ka, axyb_calibration_t *out)
{
    int n = k->count < AXYB_KIN_MAX_PARAMS ? k->count : AXYB_KIN_MAX_PARAMS;
    for (int i = 0; i < n; i++) {
        const axyb_kin_param *pp = &k->param[i];
        ka->joint[i] = (int16_t)pp->joint;
        ka->name[i] = (char *)pp->name;
        ka->nominal[i] = pp->nominal;
        ka->estimate[i] = pp->estimate;
        ka->std[i] = pp->std;
        ka->identified[i] = pp->identified != 0;
    }
    out->num_kinematic = n;
    out->kinematic_joint = ka->joint;
    out->kinematic_name = ka->name;
    out->kinematic_nominal = ka->nominal;
    out->kinematic_estimate = ka->estimate;
    out->kinematic_std = ka->std;
    out->kinematic_identified = ka->identified;
    out->kinematic_cv_position = k->cv_position;
    out->kinematic_cv_rotation = k->cv_rotation;
}

/* [station] mode continuous/both, once the continuous solve has a result: the message carries
 * it, and the time offset (daemon_continuous says why it wins over the station solve). Its
 * residuals: all pairs' up to CONTINUOUS_RESIDUALS, else that many evenly spaced over the pairs
 * in time order (continuous.h): thousands of pairs would make a message of tens of KB a minute
 * of motion; rms_* summarise them all, num_pairs counts them. */
static void continuous_message(axybd *d, const continuous_result *c, axyb_calibration_t *out,
                               axyb_transform *tool, axyb_transform *base)
{
    const axyb_result *g = &c->r.result;
    axyb_transform_inverse(&g->X, tool);
    *base = g->Y;
    out->status = AXYB_CALIBRATION_T_STATUS_OK;
    out->method = (char *)axyb_method_name(g->method);
    out->diagnostics = (char *)"continuous motion";
    memcpy(out->tool_std_rotation, g->std_tool_rot, sizeof out->tool_std_rotation);
    memcpy(out->tool_std_translation, g->std_tool_pos, sizeof out->tool_std_translation);
    memcpy(out->base_std_rotation, g->std_base_rot, sizeof out->base_std_rotation);
    memcpy(out->base_std_translation, g->std_base_pos, sizeof out->base_std_translation);
    out->rms_position = g->rms_position;
    out->rms_rotation = g->rms_rotation;
    out->num_residuals = 0;
    if (c->num_res > 0 && reserve(d, c->num_res) == 0) {
        for (size_t i = 0; i < c->num_res; i++) {
            d->msg_res_pos[i] = c->res[i].position;
            d->msg_res_rot[i] = c->res[i].rotation;
            d->msg_outlier[i] = c->res[i].outlier != 0;
        }
        out->residual_position = d->msg_res_pos;
        out->residual_rotation = d->msg_res_rot;
        out->outlier = d->msg_outlier;
        out->num_residuals = (int32_t)c->num_res;
    }
    /* The geometry, if calibrated, belongs to the station solve this message no longer carries. */
    out->num_kinematic = 0;
    out->kinematic_cv_position = out->kinematic_cv_rotation = 0;
    out->num_pairs = (int32_t)c->r.pairs;
    out->continuous_pairs = (int32_t)c->r.pairs;
    out->has_time_offset = 1;
    out->tracker_late_ms = c->r.tracker_late_ms;
    out->tracker_late_std_ms = c->r.std_ms;
}

/* The policy's last run as an LCM message; its arrays point into d, r and ka (valid until the
 * next run). */
static void calibration_message(axybd *d, int64_t utime, axyb_calibration_t *out, double *none_d,
                                int8_t *none_o, int16_t *none_j, kin_arrays *ka)
{
    policy_result r;
    policy_get_result(d->pol, &r);
    memset(out, 0, sizeof *out);
    /* A restored calibration (no solve yet, e.g. after a reset and a restart) has no residuals:
     * LCM's encoder memcpy's from the arrays even when empty, and NULL is undefined there. */
    int have = reserve(d, r.good_m > 0 ? r.good_m : 1) == 0;
    out->utime = utime;
    out->method = (char *)"";
    out->diagnostics = (char *)r.diagnostics;
    out->residual_position = have ? d->msg_res_pos : none_d;
    out->residual_rotation = have ? d->msg_res_rot : none_d;
    out->outlier = have ? d->msg_outlier : none_o;
    /* The appended feature fields (kinematics, time offset, drift) start empty, but with valid
     * array pointers for the encoder, as above. */
    out->kinematic_joint = none_j;
    out->kinematic_nominal = out->kinematic_estimate = out->kinematic_std = none_d;
    out->kinematic_identified = none_o;
    out->kinematic_name = ka->name; /* not read while num_kinematic is 0 */
    out->recalibration = d->drift.recalibration != 0;
    out->drift = d->drift.recalibration ? d->drift.text : (char *)"";
    out->num_pairs = (int32_t)r.m;
    switch (r.status) {
    case AXYB_OK:
        out->status = AXYB_CALIBRATION_T_STATUS_OK;
        break;
    case AXYB_EDEGENERATE:
        out->status = AXYB_CALIBRATION_T_STATUS_DEGENERATE;
        break;
    case AXYB_ENOCONVERGE:
        out->status = AXYB_CALIBRATION_T_STATUS_NO_CONVERGE;
        break;
    default:
        out->status = AXYB_CALIBRATION_T_STATUS_INVALID;
        break;
    }
    axyb_transform tool, base;
    axyb_transform_identity(&tool);
    axyb_transform_identity(&base);
    if (r.calibrated) {
        const axyb_result *g = r.good;
        /* TOOL = X^-1 = T_flange_tool; BASE = Y = T_world_base. */
        axyb_transform_inverse(&g->X, &tool);
        base = g->Y;
        out->method = (char *)axyb_method_name(g->method);
        memcpy(out->tool_std_rotation, g->std_tool_rot, sizeof out->tool_std_rotation);
        memcpy(out->tool_std_translation, g->std_tool_pos, sizeof out->tool_std_translation);
        memcpy(out->base_std_rotation, g->std_base_rot, sizeof out->base_std_rotation);
        memcpy(out->base_std_translation, g->std_base_pos, sizeof out->base_std_translation);
        out->rms_position = g->rms_position;
        out->rms_rotation = g->rms_rotation;
        if (have && !r.restored && r.outcome == POLICY_SOLVED) {
            out->num_residuals = (int32_t)r.good_m;
            for (size_t i = 0; i < r.good_m; i++) {
                d->msg_res_pos[i] = r.good_res[i].position;
                d->msg_res_rot[i] = r.good_res[i].rotation;
                d->msg_outlier[i] = r.good_res[i].outlier != 0;
            }
        }
        if (r.kin != NULL)
            kinematic_fields(r.kin, ka, out);
    }
    const continuous_result *c = d->cont ? continuous_good(d->cont) : NULL;
    if (c != NULL)
        continuous_message(d, c, out, &tool, &base);
    pose_of(&tool, &out->tool_in_flange);
    pose_of(&base, &out->base_in_world);
}

void publish_calibration(axybd *d)
{
    axyb_calibration_t msg;
    double none_d[1] = {0};
    int8_t none_o[1] = {0};
    int16_t none_j[1] = {0};
    kin_arrays ka;
    ka.name[0] = (char *)"";
    calibration_message(d, loop_real_us(), &msg, none_d, none_o, none_j, &ka);
    if (axyb_calibration_t_publish(d->lcm, d->cfg.calibration_channel, &msg) != 0 && !d->replay)
        daemon_set_error(d, "%s: publish failed", d->cfg.calibration_channel);
}

void publish_close(axybd *d)
{
    free(d->msg_res_pos);
    free(d->msg_res_rot);
    free(d->msg_outlier);
    d->msg_res_pos = d->msg_res_rot = NULL;
    d->msg_outlier = NULL;
    d->msg_cap = 0;
}

void publish_guidance(axybd *d)
{
    const guidance_report *g = &d->gr;
    axyb_guidance_t m;
    memset(&m, 0, sizeof m);
    m.utime = loop_real_us();
    m.pairs = g->pairs;
    m.predicted_std_max = g->std_max;
    m.predicted_std_rms = g->std_rms;
    m.target_std_pos = g->target;
    m.target_met = g->target_met != 0;
    m.stations_needed = g->stations_needed;
    m.num_joints = (int16_t)g->num_joints;
    double none[1] = {0};
    m.next_joints = g->num_joints > 0 ? (double *)g->next : none;
    m.next_expected_std_max = g->next_std_max;
    m.next_expected_std_rms = g->next_std_rms;
    m.text = (char *)g->text;
    if (axyb_guidance_t_publish(d->lcm, d->cfg.guidance_channel, &m) != 0 && !d->replay)
        daemon_set_error(d, "%s: publish failed", d->cfg.guidance_channel);
}

/* With [guidance] target_std_pos set, a calibration counts only once its predicted tool-point
 * error meets the target. */
static int target_pending(const axybd *d)
{
    return d->gd != NULL && guidance_enabled(d->gd) && d->cfg.guidance_target_std_pos > 0 &&
           !(d->gr.valid && d->gr.target_met);
}

static const char *state_name(axybd *d, const station_stats *ss, int64_t now)
{
    if (d->save_failed || d->lcm_errors >= LCM_ERROR_LIMIT)
        return "error";
    int fresh = (d->joints_last_mono && now - d->joints_last_mono < 2000000) ||
                (d->tracker_last_mono && now - d->tracker_last_mono < 2000000);
    if (d->drift.active)
        return "drift"; /* until the post-drift pairs give a calibration (drift.c) */
    if (fresh && strcmp(ss->phase, "settling") == 0)
        return "station";
    /* The guidance's target judges the station solves it predicts; a continuous solve (its own
     * thousands of pairs) stands on its own. */
    if ((policy_calibrated(d->pol) && !target_pending(d)) || (d->cont && continuous_good(d->cont)))
        return "calibrated";
    return fresh ? "collecting" : "waiting";
}

void publish_status(axybd *d, int64_t now)
{
    station_stats ss;
    inputs_counters ic;
    station_get_stats(d->st, &ss);
    inputs_get_counters(d->in, &ic);
    double dt = (now - d->status_last_mono) / 1e6;
    if (dt <= 0)
        dt = 1;
    axyb_daemon_status_t m;
    memset(&m, 0, sizeof m);
    m.utime = loop_real_us();
    m.state = (char *)state_name(d, &ss, now);
    m.pairs = store_count(d->store);
    m.stations_rejected = (int32_t)ss.rejected;
    m.last_rejection = ss.last_rejection;
    m.tracker_rate_hz = d->tracker_count / dt;
    m.joints_rate_hz = d->joints_count / dt;
    m.tracker_age_us = d->tracker_last_mono ? now - d->tracker_last_mono : -1;
    m.joints_age_us = d->joints_last_mono ? now - d->joints_last_mono : -1;
    m.tracker_link = (char *)inputs_link(d->in, 0);
    m.joints_link = (char *)inputs_link(d->in, 1);
    m.invalid_messages = (int64_t)(ic.invalid_nan + ic.invalid_quaternion + ic.invalid_joint_count +
                                   ic.invalid_other);
    m.undecodable_messages = (int64_t)(ic.undecodable + d->undecodable_commands);
    /* In mode continuous the station sees no samples: the window's admission counts instead (in
     * mode both the two judge the same samples by the same rules: the station's figures). */
    uint64_t il_t = ss.interleaved_tracker, il_j = ss.interleaved_joints;
    uint64_t dropped =
        ss.dropped_future + ss.dropped_stale + ss.dropped_joints + ss.dropped_repeats;
    uint64_t stale = ss.dropped_stale;
    const char *il_last = ss.last_interleaved, *stale_last = ss.last_stale;
    continuous_stats cs;
    if (d->cont && d->cfg.station_mode == CONFIG_MODE_CONTINUOUS) {
        continuous_get_stats(d->cont, &cs);
        il_t = cs.interleaved_tracker;
        il_j = cs.interleaved_joints;
        dropped = continuous_dropped(d->cont);
        il_last = cs.last_interleaved;
        stale = cs.dropped_stale;
        stale_last = cs.last_stale;
    }
    uint64_t interleaved = il_t + il_j;
    m.dropped_samples = (int64_t)(interleaved + dropped) + d->dropped_samples_extra;
    m.interleaved_samples = (int64_t)interleaved;
    m.unauthenticated_messages = (int64_t)(ic.auth_unsigned + ic.auth_bad);
    m.refused_commands = (int64_t)d->refused_commands;
    m.excluded_pairs = store_excluded(d->store);
    const continuous_result *cr = d->cont ? continuous_good(d->cont) : NULL;
    if (cr != NULL) {
        m.has_time_offset = 1;
        m.tracker_late_ms = cr->r.tracker_late_ms;
        m.tracker_late_std_ms = cr->r.std_ms;
    }
    m.drift_failures = d->drift.failures;
    m.drift_alarms = d->drift.alarms;
    /* A second publisher on an input channel: said once a second at most, and in last_error. */
    if (interleaved != d->logged_interleaved) {
        snprintf(d->last_error, sizeof d->last_error,
                 "interleaved sources: %llu samples of another publisher (tracker %llu, joints "
                 "%llu), no pair from a window with them; last: %s",
                 (unsigned long long)interleaved, (unsigned long long)il_t,
                 (unsigned long long)il_j, il_last);
        daemon_log("%s", d->last_error);
        d->logged_interleaved = interleaved;
    }
    /* Samples older than max_age (a recording sent again): likewise. */
    if (stale != d->logged_stale) {
        snprintf(d->last_error, sizeof d->last_error,
                 "stale input: %llu samples stamped more than [station] max_age behind the host "
                 "clock dropped (a replayed recording?); last: %s",
                 (unsigned long long)stale, stale_last);
        daemon_log("%s", d->last_error);
        d->logged_stale = stale;
    }
    m.driver_errors = (int64_t)ic.driver_errors;
    m.oversize_messages = (int64_t)(ic.oversize + d->oversize_commands);
    m.queue_full = (int64_t)ic.queue_full;
    /* The latest input problem names its kind and channel; a daemon error takes precedence. */
    char last[512];
    snprintf(last, sizeof last, "%s", d->last_error[0] ? d->last_error : ic.last_error);
    m.last_error = last;
    /* Guidance: the figures of the last report; "need ~K more stations" while the target waits
     * (in last_error when nothing else is there). */
    m.stations_needed = -1;
    if (d->gr.valid) {
        m.predicted_std_max = d->gr.std_max;
        m.predicted_std_rms = d->gr.std_rms;
        m.stations_needed = d->gr.stations_needed;
    }
    m.target_std_pos = d->cfg.guidance_target_std_pos;
    if (last[0] == '\0' && target_pending(d) && d->gr.valid)
        snprintf(last, sizeof last, "%s", d->gr.text);
    if (axyb_daemon_status_t_publish(d->lcm, d->cfg.status_channel, &m) != 0 && !d->replay)
        daemon_log("%s: publish failed", d->cfg.status_channel);
    d->tracker_count = d->joints_count = 0;
    d->status_last_mono = now;

    if (ic.auth_unsigned + ic.auth_bad != d->logged_auth) {
        daemon_log(
            "dropped unauthenticated input: unsigned %llu, bad MAC or other key %llu (totals); "
            "last: %s",
            (unsigned long long)ic.auth_unsigned, (unsigned long long)ic.auth_bad, ic.last_error);
        d->logged_auth = ic.auth_unsigned + ic.auth_bad;
    }
    /* One line per second at most about bad input, by kind. */
    const inputs_counters *o = &d->logged;
    if (ic.invalid_nan != o->invalid_nan || ic.invalid_quaternion != o->invalid_quaternion ||
        ic.invalid_joint_count != o->invalid_joint_count || ic.invalid_other != o->invalid_other ||
        ic.undecodable != o->undecodable) {
        daemon_log("dropped input: nan %llu, quaternion %llu, joint count %llu, other %llu, "
                   "undecodable %llu (totals); last: %s",
                   (unsigned long long)ic.invalid_nan, (unsigned long long)ic.invalid_quaternion,
                   (unsigned long long)ic.invalid_joint_count, (unsigned long long)ic.invalid_other,
                   (unsigned long long)ic.undecodable, ic.last_error);
        d->logged = ic;
    }

    if (m.oversize_messages != d->logged_oversize || m.queue_full != d->logged_queue_full) {
        if (d->rx) {
            lcmrx_counters rc;
            lcmrx_get_counters(d->rx, &rc);
            daemon_log("flood: %lld oversize messages dropped (over %d bytes), %lld dropped with "
                       "the input buffer full (%d bytes; its peak %zu), %llu dropped by the "
                       "kernel (totals)",
                       (long long)m.oversize_messages, d->cfg.max_message_size,
                       (long long)m.queue_full, d->cfg.input_buffer_bytes, rc.peak_bytes,
                       (unsigned long long)rc.kernel_drops);
        } else {
            daemon_log("flood: %lld oversize messages dropped (over %d bytes), input queue found "
                       "full %lld times (over %d messages; LCM drops the rest uncounted) (totals)",
                       (long long)m.oversize_messages, d->cfg.max_message_size,
                       (long long)m.queue_full, d->cfg.queue_capacity);
        }
        d->logged_oversize = m.oversize_messages;
        d->logged_queue_full = m.queue_full;
    }

    char st[128];
    snprintf(st, sizeof st, "STATUS=%s, %d pairs", m.state, m.pairs);
    if (strcmp(st, d->notified_status) != 0) {
        notify_send(d->nt, st);
        snprintf(d->notified_status, sizeof d->notified_status, "%s", st);
    }
}
