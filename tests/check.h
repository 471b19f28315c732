/* Small helpers over cmocka for the tests. */
#ifndef FLAME_TEST_CHECK_H
#define FLAME_TEST_CHECK_H
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* |a - b| <= tol, printing both on failure. */
#define assert_near(a, b, tol)                                                                  \
    do {                                                                                        \
        double a_ = (double)(a), b_ = (double)(b), t_ = (double)(tol);                          \
        if (!(fabs(a_ - b_) <= t_)) {                                                           \
            print_error("%s = %.17g, %s = %.17g: differ by %.3g > %.3g\n", #a, a_, #b, b_,      \
                        fabs(a_ - b_), t_);                                                     \
            fail();                                                                             \
        }                                                                                       \
    } while (0)

#define assert_ok(call)                                                                         \
    do {                                                                                        \
        int r_ = (int)(call);                                                                   \
        if (r_ != 0) {                                                                          \
            print_error("%s returned %d\n", #call, r_);                                         \
            fail();                                                                             \
        }                                                                                       \
    } while (0)

#endif
