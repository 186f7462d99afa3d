/* fmus common: text written as Python writes it (see pytext.h). */
#include "pytext.h"

#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "pyrepr.h"

void fmus_text_init(FmusText *t, char *buffer, size_t size)
{
    t->text = buffer;
    t->size = size;
    t->length = 0;
    if (size)
        buffer[0] = '\0';
}

/* The n bytes at s, as many as fit. */
static void put(FmusText *t, const char *s, size_t n)
{
    if (t->length + 1 >= t->size)
        return;
    if (n > t->size - 1 - t->length)
        n = t->size - 1 - t->length;
    memcpy(t->text + t->length, s, n);
    t->length += n;
    t->text[t->length] = '\0';
}

void fmus_text_put(FmusText *t, const char *s)
{
    put(t, s, strlen(s));
}

void fmus_text_printf(FmusText *t, const char *format, ...)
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

void fmus_text_float(FmusText *t, double x)
{
    char repr[FMUS_REPR_SIZE];
    fmus_text_put(t, fmus_repr_double(x, repr));
}

/* The decimal digits of an integral x (|x| < 2^1024: at most 309), exactly: x = f 2^e with f the
 * significand's integer, its digits doubled e times (a double above 2^53 is such an integer). */
void fmus_text_int(FmusText *t, double x)
{
    unsigned char digits[320];   /* least significant first */
    int n = 0, e, i;
    double f = frexp(fabs(x), &e);
    uint64_t whole;
    if (!(fabs(x) >= 1.0) || !(fabs(x) < INFINITY)) {
        fmus_text_put(t, "0");   /* |x| < 1 (no int below it here), or no number: never asked */
        return;
    }
    if (e <= 53) {
        whole = (uint64_t)fabs(x);
        e = 0;
    } else {
        whole = (uint64_t)ldexp(f, 53);
        e -= 53;
    }
    for (; whole; whole /= 10)
        digits[n++] = (unsigned char)(whole % 10);
    while (e-- > 0) {
        int carry = 0;
        for (i = 0; i < n; i++) {
            int d = digits[i] * 2 + carry;
            digits[i] = (unsigned char)(d % 10);
            carry = d / 10;
        }
        if (carry)
            digits[n++] = (unsigned char)carry;
    }
    if (x < 0)
        put(t, "-", 1);
    while (n--) {
        char c = (char)('0' + digits[n]);
        put(t, &c, 1);
    }
}

void fmus_text_bool(FmusText *t, int b)
{
    fmus_text_put(t, b ? "True" : "False");
}

static void sequence(FmusText *t, const double *x, size_t n, const char *open, const char *close,
                     int trailing_comma)
{
    size_t i;
    fmus_text_put(t, open);
    for (i = 0; i < n; i++) {
        if (i)
            fmus_text_put(t, ", ");
        fmus_text_float(t, x[i]);
    }
    if (n == 1 && trailing_comma)
        fmus_text_put(t, ",");
    fmus_text_put(t, close);
}

void fmus_text_tuple(FmusText *t, const double *x, size_t n)
{
    sequence(t, x, n, "(", ")", 1);
}

void fmus_text_list(FmusText *t, const double *x, size_t n)
{
    sequence(t, x, n, "[", "]", 0);
}

void fmus_text_repr(FmusText *t, const char *s)
{
    /* Python quotes with ' unless the string has a ' and no ", and escapes the quote, the
     * backslash, \t \n \r and the other ASCII control characters */
    char quote = strchr(s, '\'') && !strchr(s, '"') ? '"' : '\'';
    const unsigned char *p;
    put(t, &quote, 1);
    for (p = (const unsigned char *)s; *p; p++) {
        if (*p == (unsigned char)quote || *p == '\\') {
            put(t, "\\", 1);
            put(t, (const char *)p, 1);
        } else if (*p == '\t') {
            fmus_text_put(t, "\\t");
        } else if (*p == '\n') {
            fmus_text_put(t, "\\n");
        } else if (*p == '\r') {
            fmus_text_put(t, "\\r");
        } else if (*p < 0x20 || *p == 0x7f) {
            fmus_text_printf(t, "\\x%02x", (unsigned)*p);
        } else {
            put(t, (const char *)p, 1);
        }
    }
    put(t, &quote, 1);
}
