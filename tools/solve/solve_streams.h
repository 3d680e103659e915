/* axyb-solve --streams: the time offset between a tracker stream and a joint stream, and the
 * solve at it (axyb/timesync.h). */
#ifndef AXYB_SOLVE_STREAMS_H
#define AXYB_SOLVE_STREAMS_H

#include <stddef.h>

#include "axyb/axyb.h"

/* tracker_text/joints_text: the files' contents (already read within axyb-solve's caps), named
 * tname/jname in messages (FILE:LINE). opt: the solve options (method, noise, robust, tol).
 * max_offset_ms: the search range; pair_spacing_ms: axyb_stream_options' (AXYB_STREAM_SPACING_AUTO:
 * from the data). Prints the calibration JSON with "time_offset" on success.
 * Returns the exit status of axyb-solve. */
int solve_streams(const char *tname, const char *tracker_text, size_t tlen, const char *jname,
                  const char *joints_text, size_t jlen, const axyb_robot_model *model,
                  const axyb_options *opt, double max_offset_ms, double pair_spacing_ms);

#endif
