/* Helpers shared by the axybd tests (cmocka 1.1 has no double assertions). */
#ifndef AXYBD_TESTUTIL_H
#define AXYBD_TESTUTIL_H

#include <math.h>

#define assert_near(a, b, eps)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b), e_ = (eps);                                                     \
        if (!(fabs(a_ - b_) <= e_))                                                                \
            fail_msg("%s = %.17g, expected %.17g within %g", #a, a_, b_, e_);                      \
    } while (0)

#endif
