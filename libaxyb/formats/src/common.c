/* Error records and number parsing shared by the pose, model and calibration parsers. */
#include "common.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <jansson.h>

axyb_status axyb_fmt_error(axyb_error *err, axyb_status status, int line, int index,
                           const char *fmt, ...)
{
    if (err != NULL) {
        err->status = status;
        err->line = line;
        err->index = index;
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return status;
}

axyb_status axyb_fmt_clear(axyb_error *err)
{
    if (err != NULL) {
        memset(err, 0, sizeof *err);
        err->index = -1;
    }
    return AXYB_OK;
}

void axyb_fmt_trim(const char **s, size_t *n)
{
    while (*n > 0 && (**s == ' ' || **s == '\t' || **s == '\r')) {
        ++*s;
        --*n;
    }
    while (*n > 0 && ((*s)[*n - 1] == ' ' || (*s)[*n - 1] == '\t' || (*s)[*n - 1] == '\r'))
        --*n;
}

const char *axyb_fmt_parse_double(const char *s, size_t n, double *out)
{
    /* strtod needs a NUL-terminated copy; a field is a number, so 127 characters is plenty and
     * anything longer is reported rather than silently cut. */
    char buf[128];
    if (n == 0)
        return "is empty";
    if (n >= sizeof buf)
        return "is too long for a number";
    memcpy(buf, s, n);
    buf[n] = '\0';
    /* strtod skips leading blanks and accepts hex floats; a field is a plain decimal number, so
     * the first character must start one. */
    if (!(buf[0] == '-' || buf[0] == '+' || buf[0] == '.' || (buf[0] >= '0' && buf[0] <= '9'))) {
        if (strncasecmp(buf, "nan", 3) == 0)
            return "is NaN";
        if (strncasecmp(buf, "inf", 3) == 0)
            return "is infinite";
        return "is not a number";
    }
    char *end = NULL;
    errno = 0;
    double v = strtod(buf, &end);
    if (end != buf + n)
        return "is not a number";
    if (isnan(v))
        return "is NaN";
    if (isinf(v))
        return errno == ERANGE ? "is out of range" : "is infinite";
    if (strpbrk(buf, "xX") != NULL)
        return "is not a decimal number";
    *out = v;
    return NULL;
}

axyb_status axyb_fmt_json_error(axyb_error *err, const json_error_t *jerr)
{
    if (jerr->column > 0)
        return axyb_fmt_error(err, AXYB_EPARSE, jerr->line > 0 ? jerr->line : 0, -1,
                              "invalid JSON: %.160s (column %d)", jerr->text, jerr->column);
    return axyb_fmt_error(err, AXYB_EPARSE, jerr->line > 0 ? jerr->line : 0, -1,
                          "invalid JSON: %.160s", jerr->text);
}
