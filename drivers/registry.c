/* axyb drivers — the table of hardware drivers. */
#include <stddef.h>
#include <string.h>

#include "driver.h"

#ifdef AXYB_HAVE_DRIVER_ndi
#include "ndi/ndi.h"
#endif
#ifdef AXYB_HAVE_DRIVER_canopen
#include "canopen/canopen.h"
#endif

static const driver_type *const drivers[] = {
#ifdef AXYB_HAVE_DRIVER_ndi
    &ndi_driver_type,
#endif
#ifdef AXYB_HAVE_DRIVER_canopen
    &canopen_driver_type,
#endif
    NULL,
};

const driver_type *driver_at(size_t i)
{
    return i < sizeof drivers / sizeof drivers[0] ? drivers[i] : NULL;
}

const driver_type *driver_find(const char *name)
{
    for (size_t i = 0; drivers[i] != NULL; i++) {
        if (strcmp(drivers[i]->name, name) == 0)
            return drivers[i];
    }
    return NULL;
}

const char *driver_link_name(driver_link link)
{
    switch (link) {
    case DRIVER_LINK_DOWN:
        return "down";
    case DRIVER_LINK_CONNECTING:
        return "connecting";
    case DRIVER_LINK_UP:
        return "up";
    }
    return "unknown";
}
