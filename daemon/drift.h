/* axybd — the drift watch (issue 12): once calibrated, each new station is tested against the
 * calibration's prediction (axyb_drift_test: chi-square, or F with estimated noise, at [drift]
 * alpha per station). A failing station is kept in the store but excluded from the solves; a
 * passing one after it takes the failures back (chance, at rate alpha). [drift] consecutive
 * failures in a row are a drift: axyb_drift_explain names the side that moved (BASE, TOOL or
 * both) and by how much, every pair so far goes to archive/pairs-<UTC>.json (and
 * calibration.json to archive/calibration-<UTC>.json: a robot program must not keep using it),
 * the failing stations become the first pairs of the new store, the old calibration is
 * forgotten, and status says "drift" until the solve of the post-drift pairs succeeds; that
 * calibration and every later one carry recalibration = true and the drift text (in
 * calibration_t and calibration.json) until a RESET, across restarts too (drift_restore; a drift
 * not re-calibrated yet, from drift.json: drift_restore_pending). Part of
 * the daemon proper (it uses struct axybd: the store, the policy, last_error). */
#ifndef AXYBD_DRIFT_H
#define AXYBD_DRIFT_H

#include <stddef.h>

struct axybd;

typedef struct drift_watch {
    int failures;      /* failing stations in a row (the store's last pairs, excluded) */
    int alarms;        /* drifts raised since the start */
    int active;        /* a drift raised, not re-calibrated yet: status "drift" */
    int recalibration; /* the calibration in effect is a re-calibration after a drift */
    char text[400];    /* the side and the size of the last drift */
} drift_watch;

/* After a new pair was added to the store (its last pair), before the solve: tests it against
 * the calibration in effect, and raises the drift after [drift] consecutive failures. */
void drift_after_pair(struct axybd *d);
/* A solve succeeded: a drift in progress is re-calibrated. */
void drift_on_solved(struct axybd *d);
/* calibration.json text with "recalibration" and "drift" added when they apply; takes json
 * (malloc'd, may be NULL) and returns the text to write (malloc'd, or json itself). */
char *drift_json(const struct axybd *d, char *json);
/* At start: calibration.json's text (parsed already as a calibration). Its re-calibration note
 * (drift_json's keys) makes the watch's state a re-calibration after that drift again, so the
 * calibrations published and saved after a restart still say so. */
void drift_restore(struct axybd *d, const char *json, size_t len);
/* At start, after drift_restore: drift.json, written when a drift is raised, says that the
 * drift has not been re-calibrated yet; then the state is that drift again (status "drift",
 * last_error, the next calibration with the note) and no calibration is restored. When
 * calibration.json already carries the same note, the file is only removed; a corrupt one is
 * kept aside (last_error). -1 when it cannot be read (the start stops, as for the others). */
int drift_restore_pending(struct axybd *d);
/* calibration.json was written: drift.json goes once the note is in it. */
void drift_on_saved(struct axybd *d);
/* RESET: forget the drift state (not the alarm count), calibration.json's note of it, and
 * drift.json. */
void drift_reset(struct axybd *d);

#endif
