/* axybd — inputs (see inputs.h). */
#include "inputs.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "axyb_auth.h"
#include "axyb_joint_state_t.h"
#include "axyb_tracker_pose_t.h"
#include "driver.h"

/* Tracker quaternions carry a few decimals (NDI: 1e-4 per component), so the unit check is
 * looser than the solver's; within it the quaternion is normalised. */
#define QUAT_TOL 1e-3
/* An input's LCM queue while oversize messages arrive on it, and how long after the last one
 * its [lcm] queue_capacity comes back. */
#define FLOOD_QUEUE    2
#define FLOOD_QUIET_US 2000000

typedef struct input {
    inputs *owner;
    int is_tracker;
    char id[64];
    lcm_subscription_t *sub;
    const driver_type *type;
    driver *drv;
    int drained;         /* LCM messages handled in the current drain */
    int64_t oversize_at; /* CLOCK_MONOTONIC us of the latest oversize message; 0 = none */
} input;

struct inputs {
    lcm_t *lcm;
    lcmrx *rx; /* udpm: the inputs are read here, not by lcm */
    inputs_callbacks cb;
    int model_joints;
    int have_key; /* [lcm] key_file: LCM inputs must be signed */
    axyb_auth_key key;
    input in[2]; /* 0 tracker, 1 joints */

    uint64_t rx_oversize, rx_dropped, rx_kernel; /* the receiver's counts when last noted */
    int queue_capacity;                          /* per LCM subscription, messages */
    int max_message_size; /* bytes; larger payloads are dropped before decoding */
    int64_t received_us;  /* recv_utime of the LCM message being delivered; 0 = a driver's */
    inputs_counters c;
};

static void note(inputs *in, const char *channel, const char *why)
{
    snprintf(in->c.last_error, sizeof in->c.last_error, "%s: %s", channel, why);
}

static int all_finite(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* No tracker or joint measures a length or angle of 1e9 in any unit (1000 km in mm, 1e9 m): a
 * value beyond is garbage or an attack, and a pair made of it would fail every later solve
 * (libaxyb's length cap) until dropped. The index of the first such value, or -1. */
#define INPUT_MAX_MAGNITUDE 1e9
static int first_huge(const double *v, int n)
{
    for (int i = 0; i < n; i++)
        if (fabs(v[i]) > INPUT_MAX_MAGNITUDE)
            return i;
    return -1;
}

int inputs_check_tracker(tracker_sample *s, inputs_counters *c, char *why, size_t why_len)
{
    if (s->utime <= 0) {
        c->invalid_other++;
        snprintf(why, why_len, "invalid tracker sample: utime %lld", (long long)s->utime);
        return -1;
    }
    if (!s->visible)
        return 0; /* the pose fields are meaningless then */
    if (!all_finite(s->position, 3) || !all_finite(s->orientation, 4)) {
        c->invalid_nan++;
        snprintf(why, why_len, "invalid tracker sample: NaN or Inf in the pose");
        return -1;
    }
    const int big = first_huge(s->position, 3);
    if (big >= 0) {
        c->invalid_other++;
        snprintf(why, why_len, "invalid tracker sample: position %c = %g is beyond %g", "xyz"[big],
                 s -> position[big], INPUT_MAX_MAGNITUDE);
        return -1;
    }
    double *q = s->orientation;
    double norm = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (fabs(norm - 1.0) > QUAT_TOL) {
        c->invalid_quaternion++;
        snprintf(why, why_len, "invalid tracker sample: quaternion norm %.6g is not 1", norm);
        return -1;
    }
    for (int k = 0; k < 4; k++)
        q[k] /= norm;
    return 0;
}

int inputs_check_joints(const joint_sample *s, int model_joints, inputs_counters *c, char *why,
                        size_t why_len)
{
    if (s->num_joints != model_joints) {
        c->invalid_joint_count++;
        snprintf(why, why_len, "invalid joint state: %d joints, the robot model has %d",
                 s->num_joints, model_joints);
        return -1;
    }
    if (s->utime <= 0) {
        c->invalid_other++;
        snprintf(why, why_len, "invalid joint state: utime %lld", (long long)s->utime);
        return -1;
    }
    if (!all_finite(s->position, s->num_joints) ||
        (s->has_velocity && !all_finite(s->velocity, s->num_joints))) {
        c->invalid_nan++;
        snprintf(why, why_len, "invalid joint state: NaN or Inf in the joint values");
        return -1;
    }
    const int big = first_huge(s->position, s->num_joints);
    if (big >= 0) {
        c->invalid_other++;
        snprintf(why, why_len, "invalid joint state: q%d = %g is beyond %g", big + 1,
                 s->position[big], INPUT_MAX_MAGNITUDE);
        return -1;
    }
    return 0;
}

static void deliver_tracker(input *ip, tracker_sample *s, const char *where)
{
    inputs *in = ip->owner;
    char why[160];
    if (ip->id[0] != '\0' && strcmp(ip->id, s->target_id) != 0) {
        in->c.other_id++;
        return;
    }
    if (inputs_check_tracker(s, &in->c, why, sizeof why) != 0) {
        note(in, where, why);
        return;
    }
    in->c.tracker_msgs++;
    in->cb.tracker(in->cb.user, s);
}

static void deliver_joints(input *ip, const joint_sample *s, const char *where)
{
    inputs *in = ip->owner;
    char why[160];
    if (ip->id[0] != '\0' && strcmp(ip->id, s->robot_id) != 0) {
        in->c.other_id++;
        return;
    }
    if (inputs_check_joints(s, in->model_joints, &in->c, why, sizeof why) != 0) {
        note(in, where, why);
        return;
    }
    in->c.joint_msgs++;
    in->cb.joints(in->cb.user, s);
}

/* Per message, so no snprintf: a bounded copy, truncated like it. */
static void copy_id(char *dst, const char *src)
{
    size_t n = src ? strnlen(src, SAMPLE_ID_LEN - 1) : 0;
    memcpy(dst, src ? src : "", n);
    dst[n] = '\0';
}

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* A payload over max_message_size is dropped before decoding (no valid input comes close).
 * While they keep coming, the channel's LCM queue shrinks to FLOOD_QUEUE messages: each queued
 * one may be as large as the flood's, and valid input is lost to the flood anyway. */
static int oversize(input *ip, const lcm_recv_buf_t *rbuf, const char *channel)
{
    inputs *in = ip->owner;
    ip->drained++;
    if (rbuf->data_size <= (uint32_t)in->max_message_size)
        return 0;
    if (ip->oversize_at == 0)
        lcm_subscription_set_queue_capacity(ip->sub, FLOOD_QUEUE);
    ip->oversize_at = mono_us();
    in->c.oversize++;
    char why[96];
    snprintf(why, sizeof why, "oversize message: %u bytes > max_message_size %d",
             (unsigned)rbuf->data_size, in->max_message_size);
    note(in, channel, why);
    return 1;
}

/* With a key, the received bytes themselves are checked (consumed: what the decoder used). */
static int authentic(inputs *in, const lcm_recv_buf_t *rbuf, int consumed, const char *channel)
{
    if (!in->have_key)
        return 1;
    axyb_auth_result r = axyb_auth_verify_encoded(&in->key, rbuf->data, (size_t)consumed);
    if (r == AXYB_AUTH_OK)
        return 1;
    if (r == AXYB_AUTH_UNSIGNED)
        in->c.auth_unsigned++;
    else
        in->c.auth_bad++;
    char why[96];
    snprintf(why, sizeof why, "dropped: %s (a key_file is set: inputs must be signed)",
             axyb_auth_result_name(r));
    note(in, channel, why);
    return 0;
}

/* Raw subscriptions: the generated typed handlers print and swallow decode errors, which would
 * leave truncated and foreign payloads uncounted. */
static void on_tracker_lcm(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    input *ip = user;
    if (oversize(ip, rbuf, channel))
        return;
    axyb_tracker_pose_t m;
    memset(&m, 0, sizeof m);
    int used = axyb_tracker_pose_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (used < 0) {
        /* The generated decoder returns without freeing what it allocated so far; on a zeroed
         * message its cleanup frees exactly that. */
        axyb_tracker_pose_t_decode_cleanup(&m);
        ip->owner->c.undecodable++;
        note(ip->owner, channel, "undecodable payload (truncated, or not axyb_tracker_pose_t)");
        return;
    }
    if (!authentic(ip->owner, rbuf, used, channel)) {
        axyb_tracker_pose_t_decode_cleanup(&m);
        return;
    }
    tracker_sample s;
    memset(&s, 0, sizeof s);
    s.utime = m.utime;
    ip->owner->received_us = rbuf->recv_utime;
    s.sender = ip->owner->rx != NULL ? lcmrx_sender(ip->owner->rx) : 0;
    copy_id(s.tracker_id, m.tracker_id);
    copy_id(s.target_id, m.target_id);
    s.frame = m.frame;
    memcpy(s.position, m.position, sizeof s.position);
    memcpy(s.orientation, m.orientation, sizeof s.orientation);
    s.error_rms = m.error_rms;
    s.visible = m.visible != 0;
    axyb_tracker_pose_t_decode_cleanup(&m);
    deliver_tracker(ip, &s, channel);
}

static void on_joints_lcm(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    input *ip = user;
    inputs *in = ip->owner;
    if (oversize(ip, rbuf, channel))
        return;
    axyb_joint_state_t m;
    memset(&m, 0, sizeof m);
    int used = axyb_joint_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m);
    if (used < 0) {
        if (m.num_joints < 0)
            m.num_joints = 0; /* cleanup walks the arrays by these counts */
        if (m.num_velocities < 0)
            m.num_velocities = 0;
        axyb_joint_state_t_decode_cleanup(&m);
        in->c.undecodable++;
        note(in, channel, "undecodable payload (truncated, or not axyb_joint_state_t)");
        return;
    }
    if (!authentic(in, rbuf, used, channel)) {
        axyb_joint_state_t_decode_cleanup(&m);
        return;
    }
    joint_sample s;
    memset(&s, 0, sizeof s);
    s.utime = m.utime;
    in->received_us = rbuf->recv_utime;
    s.sender = in->rx != NULL ? lcmrx_sender(in->rx) : 0;
    copy_id(s.robot_id, m.robot_id);
    int ok = 1;
    if (m.num_joints < 1 || m.num_joints > SAMPLE_MAX_JOINTS) {
        in->c.invalid_joint_count++;
        char why[96];
        snprintf(why, sizeof why, "invalid joint state: num_joints %d outside 1..%d", m.num_joints,
                 SAMPLE_MAX_JOINTS);
        note(in, channel, why);
        ok = 0;
    } else if (m.num_velocities != 0 && m.num_velocities != m.num_joints) {
        in->c.invalid_other++;
        note(in, channel, "invalid joint state: num_velocities is neither 0 nor num_joints");
        ok = 0;
    } else {
        s.num_joints = m.num_joints;
        memcpy(s.position, m.position, sizeof(double) * (size_t)m.num_joints);
        s.has_velocity = m.num_velocities > 0;
        if (s.has_velocity)
            memcpy(s.velocity, m.velocity, sizeof(double) * (size_t)m.num_velocities);
    }
    axyb_joint_state_t_decode_cleanup(&m);
    if (ok)
        deliver_joints(ip, &s, channel);
}

static void on_driver_sample(void *user, const void *sample)
{
    input *ip = user;
    ip->owner->received_us = 0; /* a driver delivers as it reads: the sample is fresh */
    if (ip->is_tracker) {
        tracker_sample s = *(const tracker_sample *)sample;
        deliver_tracker(ip, &s, ip->type->name);
    } else {
        deliver_joints(ip, (const joint_sample *)sample, ip->type->name);
    }
}

static int open_one(inputs *in, input *ip, const config_input *ci, int is_tracker, char *err,
                    size_t err_len)
{
    ip->owner = in;
    ip->is_tracker = is_tracker;
    snprintf(ip->id, sizeof ip->id, "%s", ci->id);
    if (strcmp(ci->source, "lcm") == 0 && in->rx != NULL) {
        /* The receiver drops oversize messages before copying them and bounds its buffer in
         * bytes: no per-subscription queue then. */
        if (lcmrx_subscribe(in->rx, ci->channel, is_tracker ? on_tracker_lcm : on_joints_lcm, ip) !=
            0) {
            snprintf(err, err_len, "cannot subscribe to %s", ci->channel);
            return -1;
        }
        return 0;
    }
    if (strcmp(ci->source, "lcm") == 0) {
        ip->sub =
            lcm_subscribe(in->lcm, ci->channel, is_tracker ? on_tracker_lcm : on_joints_lcm, ip);
        if (ip->sub == NULL) {
            snprintf(err, err_len, "cannot subscribe to %s", ci->channel);
            return -1;
        }
        /* Bounds LCM's memory: it queues whole messages of any size (up to 256 MB) before the
         * handler can look at them, so the count is the only bound there is. */
        lcm_subscription_set_queue_capacity(ip->sub, in->queue_capacity);
        return 0;
    }
    ip->type = driver_find(ci->source);
    if (ip->type == NULL) {
        snprintf(err, err_len, "[%s] source '%s' is not built in",
                 is_tracker ? "tracker" : "joints", ci->source);
        return -1;
    }
    driver_option opts[CONFIG_MAX_DRIVER_OPTIONS];
    size_t n = config_driver_options(ci, opts, CONFIG_MAX_DRIVER_OPTIONS);
    char derr[200] = "";
    if (ip->type->open(opts, n, on_driver_sample, ip, &ip->drv, derr, sizeof derr) != 0) {
        snprintf(err, err_len, "[%s] %s: %s", is_tracker ? "tracker" : "joints", ci->source, derr);
        ip->drv = NULL;
        return -1;
    }
    return 0;
}

inputs *inputs_open(const config *cfg, int model_joints, lcm_t *lcm, lcmrx *rx,
                    const inputs_callbacks *cb, char *err, size_t err_len)
{
    inputs *in = calloc(1, sizeof *in);
    if (in == NULL) {
        snprintf(err, err_len, "out of memory");
        return NULL;
    }
    in->lcm = lcm;
    in->rx = rx;
    in->cb = *cb;
    in->model_joints = model_joints;
    in->queue_capacity = cfg->queue_capacity;
    in->max_message_size = cfg->max_message_size;
    in->have_key = cfg->lcm_key_file[0] != '\0';
    if (in->have_key)
        in->key = cfg->lcm_key;
    if (open_one(in, &in->in[0], &cfg->tracker, 1, err, err_len) != 0 ||
        open_one(in, &in->in[1], &cfg->joints, 0, err, err_len) != 0) {
        inputs_close(in);
        return NULL;
    }
    return in;
}

void inputs_close(inputs *in)
{
    if (in == NULL)
        return;
    for (int i = 0; i < 2; i++) {
        if (in->in[i].sub)
            lcm_unsubscribe(in->lcm, in->in[i].sub);
        if (in->in[i].drv)
            in->in[i].type->close(in->in[i].drv);
    }
    free(in);
}

void inputs_fds(inputs *in, int fds[2])
{
    for (int i = 0; i < 2; i++)
        fds[i] = in->in[i].drv ? in->in[i].type->fd(in->in[i].drv) : -1;
}

void inputs_on_readable(inputs *in, int fd, int64_t mono_us)
{
    for (int i = 0; i < 2; i++) {
        input *ip = &in->in[i];
        if (ip->drv && ip->type->fd(ip->drv) == fd) {
            ip->type->on_readable(ip->drv, mono_us);
            return;
        }
    }
}

void inputs_on_timer(inputs *in, int64_t mono_us)
{
    for (int i = 0; i < 2; i++) {
        input *ip = &in->in[i];
        if (ip->drv) {
            int64_t d = ip->type->next_deadline(ip->drv);
            if (d >= 0 && d <= mono_us)
                ip->type->on_timer(ip->drv, mono_us);
        }
    }
}

int64_t inputs_next_deadline(inputs *in)
{
    int64_t best = -1;
    for (int i = 0; i < 2; i++) {
        input *ip = &in->in[i];
        if (ip->drv) {
            int64_t d = ip->type->next_deadline(ip->drv);
            if (d >= 0 && (best < 0 || d < best))
                best = d;
        }
    }
    return best;
}

int64_t inputs_received_us(const inputs *in)
{
    return in->received_us;
}

const char *inputs_link(inputs *in, int which)
{
    input *ip = &in->in[which ? 1 : 0];
    if (ip->drv == NULL)
        return "lcm";
    return driver_link_name(ip->type->link(ip->drv));
}

void inputs_get_counters(inputs *in, inputs_counters *out)
{
    if (in->rx != NULL) {
        lcmrx_counters rc;
        lcmrx_get_counters(in->rx, &rc);
        char why[120]; /* with the channel, within last_error */
        if (rc.oversize != in->rx_oversize) {
            snprintf(why, sizeof why,
                     "oversize message: %u bytes > max_message_size %d (dropped before copying)",
                     (unsigned)rc.last_oversize_bytes, in->max_message_size);
            note(in, rc.last_oversize_channel, why);
            in->rx_oversize = rc.oversize;
        }
        if (rc.dropped != in->rx_dropped) {
            snprintf(why, sizeof why,
                     "input buffer full: %llu messages dropped (loop stalled or a flood; [lcm] "
                     "input_buffer_bytes)",
                     (unsigned long long)rc.dropped);
            note(in, "lcm", why);
            in->rx_dropped = rc.dropped;
        }
        if (rc.kernel_drops != in->rx_kernel) {
            snprintf(why, sizeof why,
                     "socket buffer full: %llu datagrams dropped by the kernel (faster than the "
                     "input reader)",
                     (unsigned long long)rc.kernel_drops);
            note(in, "lcm", why);
            in->rx_kernel = rc.kernel_drops;
        }
        *out = in->c;
        out->oversize += rc.oversize;
        /* Losses either side of the reader thread: its buffer full, or the kernel's. */
        out->queue_full += rc.dropped + rc.kernel_drops;
    } else {
        *out = in->c;
    }
    out->driver_errors = 0;
    for (int i = 0; i < 2; i++) {
        input *ip = &in->in[i];
        if (ip->drv) {
            driver_stats ds;
            memset(&ds, 0, sizeof ds);
            ip->type->stats(ip->drv, &ds);
            out->driver_errors += ds.bad_crc + ds.truncated + ds.garbage + ds.device_errors;
            if (ds.last_error[0] != '\0' && out->last_error[0] == '\0')
                snprintf(out->last_error, sizeof out->last_error, "%s: %s", ip->type->name,
                         ds.last_error);
        }
    }
}

void inputs_drain_begin(inputs *in)
{
    for (int i = 0; i < 2; i++)
        in->in[i].drained = 0;
}

int inputs_drain_end(inputs *in)
{
    int most = 0;
    for (int i = 0; i < 2; i++) {
        input *ip = &in->in[i];
        if (ip->sub != NULL && ip->drained > in->queue_capacity)
            in->c.queue_full++;
        if (ip->oversize_at != 0 && mono_us() - ip->oversize_at > FLOOD_QUIET_US) {
            lcm_subscription_set_queue_capacity(ip->sub, in->queue_capacity);
            ip->oversize_at = 0;
        }
        if (ip->drained > most)
            most = ip->drained;
    }
    return most;
}
