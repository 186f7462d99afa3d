/* fmus common: text written as Python writes it, for the messages that must read as the Python
 * runtime's do: the models' explain ("ValueError: step size must be positive and finite, got
 * 0.0"), the standalone layer's messages.
 *
 * An FmusText is a caller's buffer filled from the left; what does not fit is cut off (never past
 * the buffer), and it is NUL-terminated while its size is not 0. Values are put as Python's repr
 * and f-strings put them: a float by fmus_repr_double (pyrepr.h), an integral float as int(x), a
 * bool as True or False, a tuple or list of floats, a str in quotes with Python's escapes.
 */
#ifndef FMUS_COMMON_PYTEXT_H
#define FMUS_COMMON_PYTEXT_H

#include <stddef.h>
#include "platform.h"

FMUS_INTERNAL_BEGIN

typedef struct {
    char *text;
    size_t size;
    size_t length;      /* of the text written (below size: what is cut off is not counted) */
} FmusText;

void fmus_text_init(FmusText *t, char *buffer, size_t size);
void fmus_text_put(FmusText *t, const char *s);
/* printf into the text: integers and strings only (no floating conversion: fmus_text_float) */
void fmus_text_printf(FmusText *t, const char *format, ...);
void fmus_text_float(FmusText *t, double x);                     /* repr(x): 0.001, 1e-05, -inf, nan */
void fmus_text_int(FmusText *t, double x);                       /* repr(int(x)) of an integral x: -1000 */
void fmus_text_bool(FmusText *t, int b);                         /* True, False */
void fmus_text_tuple(FmusText *t, const double *x, size_t n);    /* (0.5, 1.0), (2.0,) */
void fmus_text_list(FmusText *t, const double *x, size_t n);     /* [0.0, 0.5] */
void fmus_text_repr(FmusText *t, const char *s);                 /* repr(s) of a str (UTF-8 kept as it is) */

FMUS_INTERNAL_END

#endif /* FMUS_COMMON_PYTEXT_H */
