/* fmus standalone: the text of messages, written as the Python runtime writes it.
 *
 * A Text is a caller's buffer filled from the left; what does not fit is cut off (never past
 * the buffer), and it is always NUL-terminated. Values are put as Python's repr puts them: a
 * Real by fmus_repr_double, an Integer in decimal, a Boolean "True" or "False", a string in
 * quotes with Python's escapes.
 */
#ifndef FMUS_STANDALONE_TEXT_H
#define FMUS_STANDALONE_TEXT_H

#include <stddef.h>

typedef struct {
    char *text;
    size_t size, length;
} Text;

void text_init(Text *t, char *buffer, size_t size);
void text_put(Text *t, const char *s);
/* printf into the text: integers and strings only (no floating conversion: see text_real) */
void text_printf(Text *t, const char *format, ...);
void text_real(Text *t, double x);                 /* repr(x) */
void text_value(Text *t, int type, double value);  /* a value of an FMUS_REAL/INTEGER/BOOLEAN variable */
void text_repr(Text *t, const char *s);            /* repr(s) of a str (UTF-8 kept as it is) */

/* `text` with each '%' doubled (a printf format that prints `text`), into `out`. */
void text_escape_percent(const char *text, char *out, size_t size);

#endif /* FMUS_STANDALONE_TEXT_H */
