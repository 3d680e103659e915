/* libFuzzer target: the axybd config parser on arbitrary bytes. Every input must parse or be
 * rejected with line-numbered errors; no crash, no leak, no error without a message. */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    config *cfg = malloc(sizeof *cfg);
    config_errors *errs = malloc(sizeof *errs);
    if (cfg == NULL || errs == NULL) {
        free(cfg);
        free(errs);
        return 0;
    }
    int rc = config_parse((const char *)data, size, cfg, errs);
    if (rc != 0 && errs->count == 0)
        abort(); /* a failure must say why */
    for (int i = 0; i < errs->count; i++) {
        if (errs->items[i].message[0] == '\0' || errs->items[i].line < 0)
            abort();
        if (i > 0 && errs->items[i].line < errs->items[i - 1].line)
            abort(); /* sorted by line */
    }
    if (rc == 0) {
        driver_option o[CONFIG_MAX_DRIVER_OPTIONS];
        size_t n = config_driver_options(&cfg->tracker, o, CONFIG_MAX_DRIVER_OPTIONS);
        for (size_t i = 0; i < n; i++)
            if (o[i].line <= 0 || strlen(o[i].key) == 0)
                abort();
    }
    free(cfg);
    free(errs);
    return 0;
}
