/* Helpers shared by the formats parsers. Internal to axyb_formats, not installed. */
#ifndef AXYB_FORMATS_COMMON_H
#define AXYB_FORMATS_COMMON_H

#include <stddef.h>

#include "axyb/status.h"

/* Fills err (may be NULL) with status, 1-based line (0 = whole text), index (-1 = none) and a
 * printf-style message; returns status. */
axyb_status axyb_fmt_error(axyb_error *err, axyb_status status, int line, int index,
                           const char *fmt, ...) __attribute__((format(printf, 5, 6)));
/* Clears err (may be NULL); returns AXYB_OK. */
axyb_status axyb_fmt_clear(axyb_error *err);

/* Parses the whole of s[0..n) (surrounding blanks already trimmed) as one finite double.
 * Returns NULL on success, else a static phrase saying what is wrong ("is empty",
 * "is not a number", "is NaN", "is infinite", "is out of range", "is too long"). */
const char *axyb_fmt_parse_double(const char *s, size_t n, double *out);

/* A jansson load error as EPARSE at its line: "invalid JSON: TEXT (column N)". */
struct json_error_t;
axyb_status axyb_fmt_json_error(axyb_error *err, const struct json_error_t *jerr);

/* Trims blanks (space, tab, CR) from both ends of [*s, *s + *n). */
void axyb_fmt_trim(const char **s, size_t *n);

#endif
