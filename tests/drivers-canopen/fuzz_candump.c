/* libFuzzer: the candump line parser on arbitrary bytes. Every line must be parsed, skipped or
 * rejected without reading past its length; every frame that parses must survive a round trip
 * through the writer unchanged. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "candump.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *s = (const char *)data;
    size_t start = 0;
    while (start <= size) {
        size_t end = start;
        while (end < size && s[end] != '\n')
            end++;
        size_t len = end - start + (end < size ? 1 : 0);
        /* a copy of exactly the line, so ASan sees any read past it */
        char *line = malloc(len ? len : 1);
        if (line == NULL)
            return 0;
        memcpy(line, s + start, len);
        candump_record r, r2;
        char err[160];
        int rc = candump_parse_line(line, len, &r, err, sizeof err);
        if (rc == CANDUMP_ERROR && (err[0] == '\0' || strncmp(err, "column ", 7) != 0))
            abort(); /* every rejection says where */
        if (rc == CANDUMP_FRAME) {
            if (r.frame.len > CAN_MAX_DLEN || r.utime < 0)
                abort();
            char out[128];
            int n = candump_format_line(&r, out, sizeof out);
            if (n <= 0)
                abort();
            if (candump_parse_line(out, (size_t)n, &r2, err, sizeof err) != CANDUMP_FRAME)
                abort();
            if (memcmp(&r, &r2, sizeof r) != 0)
                abort();
        }
        free(line);
        if (end >= size)
            break;
        start = end + 1;
    }
    return 0;
}
