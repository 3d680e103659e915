/* axyb formats — timestamped streams for calibration from continuous motion (axyb/timesync.h):
 * the tracker CSV, the joints CSV, and the "time_offset" block of the calibration JSON.
 *
 * Tracker CSV: a header, then one row per sample; columns by name, in any order:
 *   utime                              integer microseconds on the tracker's clock
 *   a_tx,a_ty,a_tz,a_qw,a_qx,a_qy,a_qz A = T_world_tool (translation, unit quaternion w,x,y,z)
 *   visible (optional)                 0 = dropout (the A fields are then not checked), else 1
 *   sigma_pos, sigma_rot_rad or sigma_rot_deg (optional): the sample's noise, 0 = global
 * Joints CSV: utime (the joints' clock), q1..qN (N = the model's joint count).
 * '#' comments and blank lines are allowed; every row has the header's fields, each a finite
 * number. Like the rest of axyb_formats these work on text in memory; on failure err->line is
 * the 1-based line and err->message says what is wrong, without the location. */
#ifndef AXYB_STREAMS_H
#define AXYB_STREAMS_H

#include <stddef.h>

#include "axyb/axyb.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Parsed streams own their arrays: lines[i] is the file line of sample i. Times need not be
 * increasing here (axyb_stream_check_* says so with the sample index, which lines maps back). */
typedef struct axyb_tracker_stream {
    axyb_stream_pose *samples;
    int *lines;
    size_t count;
} axyb_tracker_stream;

typedef struct axyb_joint_stream {
    axyb_stream_joints *samples;
    int *lines;
    size_t count;
    int joints;
} axyb_joint_stream;

/* tol: the quaternion tolerance (|q| - 1), as for pose files. */
axyb_status axyb_tracker_csv_parse(const char *text, size_t len, double tol,
                                   axyb_tracker_stream *out, axyb_error *err);
void axyb_tracker_stream_free(axyb_tracker_stream *s);
/* joints: the model's joint count; the header must have exactly q1..q<joints>. */
axyb_status axyb_joints_csv_parse(const char *text, size_t len, int joints, axyb_joint_stream *out,
                                  axyb_error *err);
void axyb_joint_stream_free(axyb_joint_stream *s);

/* A calibration JSON object (axyb_calibration_json's output, or any JSON object text) with
 * "time_offset": {"tracker_late_ms": late, "std_ms": std} added as its last member (replacing
 * one already there). Returns a malloc'd string, or NULL when json is not an object or memory
 * ran out. axybd writes calibration.json with it, axyb-solve --streams prints it. */
char *axyb_time_offset_json_append(const char *json, double tracker_late_ms, double std_ms);

#ifdef __cplusplus
}
#endif

#endif
