/* axybd — the bounded pair store and its persistence in the state directory.
 *
 * Files (all written atomically: temp file, fsync, rename, fsync of the directory, so a crash or
 * kill -9 leaves either the old or the new version, never a torn one):
 *   pairs.json        the collected pairs (averaged joints and tracker pose per station)
 *   pairs.json.bak    the previous generation of pairs.json (a hard link kept at each save)
 *   calibration.json  the latest calibration (axyb_calibration_json: tool_in_flange, base_in_world)
 *   archive/pairs-<UTC time>.json  the pairs as they were before each reset command
 * A pairs.json that is corrupt (read, but not a valid pair file) is renamed to pairs.json.corrupt
 * (or .corrupt.2, .3, ...: never over an earlier one) and the .bak generation is loaded instead.
 * A state file that cannot be read at all (permissions, I/O errors) is not corrupt: it is left
 * as it is and the daemon does not start, so nothing is ever overwritten. */
#ifndef AXYBD_STORE_H
#define AXYBD_STORE_H

#include <stddef.h>

#include "station.h"

typedef struct store store;

/* dir: the state directory (created if missing when saving). NULL when out of memory. */
store *store_create(const char *dir, int max_pairs);
void store_destroy(store *s);
void store_set_max(store *s, int max_pairs); /* drops the oldest pairs beyond it */

/* Loads pairs.json. Returns 0 (loaded, or no file yet), 1 when pairs.json was corrupt or missing
 * and the .bak generation was loaded instead (msg says why), -1 when neither was valid (msg
 * names the file, line and cause; the store is empty and the corrupt files are kept aside), -2
 * when a file could not be read at all or a corrupt one could not be kept aside (msg says
 * which and why; nothing was moved: the caller must not start, or a save would overwrite it). */
int store_load(store *s, char *msg, size_t msg_len);
/* Moves dir/name aside to name.corrupt (or the first free name.corrupt.N). 0 with the new
 * name in kept, or -1 with msg. */
int store_keep_corrupt(const char *dir, const char *name, char *kept, size_t kept_len, char *msg,
                       size_t msg_len);
/* Saves pairs.json. 0 or -1 with msg. */
int store_save(store *s, char *msg, size_t msg_len);
/* Saves pairs.json as the start of a new history (the old one archived, store_archive): the
 * previous generation is not kept as pairs.json.bak, and the .bak there is removed. 0 or -1. */
int store_save_restart(store *s, char *msg, size_t msg_len);

/* Appends; when full the oldest pair is dropped (returns 1 then, else 0). */
int store_add(store *s, const station_pair *p);
/* Marks a pair excluded from the solves (1) or included again (0); it stays in the store and in
 * pairs.json ("excluded": true). 0, or -1 when out of range. */
int store_exclude(store *s, int index, int excluded);
void store_clear(store *s);
int store_count(const store *s);    /* every pair, excluded ones too */
int store_excluded(const store *s); /* how many are excluded */
/* Writes the pairs (pairs.json's format) to DIR/archive/pairs-<UTC time>.json, under a name no
 * earlier archive has (-1, -2, ... appended when needed), durably. 0 with the path in path, or
 * -1 with msg. */
int store_archive(const store *s, char *path, size_t path_len, char *msg, size_t msg_len);
const station_pair *store_get(const store *s, int index);

/* Writes dir/name atomically (temp, fsync, [link old to name.bak], rename, fsync dir). */
int store_write_file(const char *dir, const char *name, const char *data, size_t len,
                     int keep_backup, char *msg, size_t msg_len);
/* Reads dir/name into a malloc'd NUL-terminated buffer; NULL with msg (ENOENT: msg empty). */
char *store_read_file(const char *dir, const char *name, size_t *len, char *msg, size_t msg_len);

/* The pairs.json text of a store, and its parser (exposed for tests). */
char *store_to_json(const store *s);
int store_from_json(store *s, const char *text, size_t len, const char *name, char *msg,
                    size_t msg_len);

#endif
