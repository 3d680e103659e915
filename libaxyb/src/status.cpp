// Status names and the error record.
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "internal.hpp"

extern "C" const char *axyb_status_name(axyb_status status)
{
    switch (status) {
    case AXYB_OK:
        return "ok";
    case AXYB_EINVAL:
        return "invalid-argument";
    case AXYB_EINPUT:
        return "invalid-input";
    case AXYB_EDEGENERATE:
        return "degenerate";
    case AXYB_ENOCONVERGE:
        return "no-convergence";
    case AXYB_ENOMEM:
        return "out-of-memory";
    case AXYB_EPARSE:
        return "parse-error";
    case AXYB_ECANCELLED:
        return "cancelled";
    }
    return "unknown";
}

namespace axyb
{

axyb_status set_error(axyb_error *err, axyb_status status, int index, const char *fmt, ...)
{
    if (err != nullptr) {
        err->status = status;
        err->index = index;
        err->line = 0;
        va_list ap;
        va_start(ap, fmt);
        std::vsnprintf(err->message, sizeof err->message, fmt, ap);
        va_end(ap);
    }
    return status;
}

axyb_status clear_error(axyb_error *err)
{
    if (err != nullptr)
        std::memset(err, 0, sizeof *err);
    return AXYB_OK;
}

} // namespace axyb
