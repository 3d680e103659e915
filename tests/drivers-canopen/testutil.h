/* Shared bits of the CANopen tests. cmocka 1.1.5 (Debian 12) has no double comparison. */
#ifndef AXYB_TEST_CANOPEN_UTIL_H
#define AXYB_TEST_CANOPEN_UTIL_H

#include <math.h>

#define assert_near(a, b, tol)                                                                     \
    do {                                                                                           \
        double a_ = (a), b_ = (b), t_ = (tol);                                                     \
        if (!(fabs(a_ - b_) <= t_))                                                                \
            print_error("%s = %.12g, %s = %.12g, |diff| %.3g > %.3g\n", #a, a_, #b, b_,            \
                        fabs(a_ - b_), t_);                                                        \
        assert_true(fabs(a_ - b_) <= t_);                                                          \
    } while (0)

#endif
