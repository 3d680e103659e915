/* axyb — status codes and the error record every libaxyb call fills on failure. */
#ifndef AXYB_STATUS_H
#define AXYB_STATUS_H

#ifdef __cplusplus
extern "C" {
#endif

typedef enum axyb_status {
    AXYB_OK = 0,
    AXYB_EINVAL = 1,      /* bad argument: NULL pointer, size out of range, unknown name */
    AXYB_EINPUT = 2,      /* bad data: NaN/Inf, non-unit quaternion, non-orthonormal rotation */
    AXYB_EDEGENERATE = 3, /* the data cannot determine X and Y; the message names the condition */
    AXYB_ENOCONVERGE = 4, /* iterative refinement did not converge */
    AXYB_ENOMEM = 5,      /* allocation failed inside the library */
    AXYB_EPARSE = 6,      /* text format: the message and line say what and where */
    AXYB_ECANCELLED = 7   /* the caller's cancel callback asked a long call to stop */
} axyb_status;

/* Filled by every call that fails (and cleared by those that succeed). `index` names the pair
 * (0-based) or joint the problem belongs to, -1 if none; `line` is the 1-based text line for
 * parsers, 0 otherwise. The message is complete on its own, e.g.
 * "pair 7: A rotation is not orthonormal (|R^T R - I| = 3.1e-02 > 1e-06)". */
typedef struct axyb_error {
    axyb_status status;
    int index;
    int line;
    char message[256];
} axyb_error;

/* Stable lower-case name of a status, e.g. "degenerate". */
const char *axyb_status_name(axyb_status status);

#ifdef __cplusplus
}
#endif

#endif
