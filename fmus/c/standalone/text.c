/* fmus standalone: the text of messages (see text.h). */
#include "text.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "../common/pyrepr.h"
#include "model.h"

void text_init(Text *t, char *buffer, size_t size)
{
    t->text = buffer;
    t->size = size;
    t->length = 0;
    if (size)
        buffer[0] = '\0';
}

void text_put(Text *t, const char *s)
{
    size_t n = strlen(s);
    if (t->length + 1 >= t->size)
        return;
    if (n > t->size - 1 - t->length)
        n = t->size - 1 - t->length;
    memcpy(t->text + t->length, s, n);
    t->length += n;
    t->text[t->length] = '\0';
}

void text_printf(Text *t, const char *format, ...)
{
    va_list args;
    int n;
    if (t->length + 1 >= t->size)
        return;
    va_start(args, format);
    n = vsnprintf(t->text + t->length, t->size - t->length, format, args);
    va_end(args);
    if (n > 0)
        t->length += (size_t)n < t->size - t->length ? (size_t)n : t->size - 1 - t->length;
}

void text_real(Text *t, double x)
{
    char repr[FMUS_REPR_SIZE];
    text_put(t, fmus_repr_double(x, repr));
}

void text_value(Text *t, int type, double value)
{
    if (type == FMUS_REAL)
        text_real(t, value);
    else if (type == FMUS_BOOLEAN)
        text_put(t, value != 0.0 ? "True" : "False");
    else
        text_printf(t, "%d", (int)value);
}

void text_repr(Text *t, const char *s)
{
    /* Python quotes with ' unless the string has a ' and no ", and escapes the quote, the
     * backslash, \t \n \r and the other ASCII control characters */
    char quote = strchr(s, '\'') && !strchr(s, '"') ? '"' : '\'';
    char one[2] = {0, 0};
    const unsigned char *p;
    one[0] = quote;
    text_put(t, one);
    for (p = (const unsigned char *)s; *p; p++) {
        if (*p == (unsigned char)quote || *p == '\\') {
            one[0] = (char)*p;
            text_put(t, "\\");
            text_put(t, one);
        } else if (*p == '\t') {
            text_put(t, "\\t");
        } else if (*p == '\n') {
            text_put(t, "\\n");
        } else if (*p == '\r') {
            text_put(t, "\\r");
        } else if (*p < 0x20 || *p == 0x7f) {
            text_printf(t, "\\x%02x", (unsigned)*p);
        } else {
            one[0] = (char)*p;
            text_put(t, one);
        }
    }
    one[0] = quote;
    text_put(t, one);
}

void text_escape_percent(const char *text, char *out, size_t size)
{
    size_t i, j = 0;
    if (!size)
        return;
    for (i = 0; text[i] && j + 2 < size; i++) {
        if (text[i] == '%')
            out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}
