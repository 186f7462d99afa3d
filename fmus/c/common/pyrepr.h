/* fmus common: a double as Python's repr writes it, for messages that must read as the Python
 * runtime's do ("t=0.001", "1e-05", "1e+300", "-inf", "nan", "3.0").
 *
 * The digits are the shortest that read back as the same double, and among those the closest
 * (David Gay's mode 0, which Python uses), computed exactly with integers: no printf, no strtod,
 * so neither the C library nor the host's locale can change them. The layout is Python's: an
 * exponent where the decimal exponent is below -4 or above 15, else the plain decimal with ".0"
 * if it has no fraction.
 */
#ifndef FMUS_COMMON_PYREPR_H
#define FMUS_COMMON_PYREPR_H

#include "platform.h"

FMUS_INTERNAL_BEGIN

/* Enough for every double's repr and its NUL ("-2.2250738585072014e-308" is 24 characters). */
#define FMUS_REPR_SIZE 32

/* repr(x) in `text`; returns `text`. */
char *fmus_repr_double(double x, char text[FMUS_REPR_SIZE]);

FMUS_INTERNAL_END

#endif /* FMUS_COMMON_PYREPR_H */
