/* The models' error messages (plant/message.h): floats by fmus/c/common/pyrepr.c, Python's repr. */
#include "message.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

#include "../fmus/c/common/pyrepr.h"

void message_start(Message *m, char *text, size_t size)
{
    m->text = text;
    m->size = size;
    m->length = 0;
    if (size)
        text[0] = '\0';
}

static void put(Message *m, const char *s, size_t n)
{
    if (m->length + 1 < m->size) {
        size_t room = m->size - 1 - m->length, take = n < room ? n : room;
        memcpy(m->text + m->length, s, take);
        m->text[m->length + take] = '\0';
    }
    m->length += n;
}

void message_str(Message *m, const char *s)
{
    put(m, s, strlen(s));
}

void message_float(Message *m, double x)
{
    char text[FMUS_REPR_SIZE];
    message_str(m, fmus_repr_double(x, text));
}

/* The decimal digits of an integral x (|x| < 2^1024: at most 309), exactly: x = f 2^e with f the
 * significand's integer, its digits doubled e times (a double above 2^53 is such an integer). */
void message_int(Message *m, double x)
{
    unsigned char digits[320];   /* least significant first */
    int n = 0, e, i;
    double f = frexp(fabs(x), &e);
    uint64_t whole;
    if (!(fabs(x) >= 1.0) || !(fabs(x) < INFINITY)) {
        message_str(m, "0");   /* |x| < 1 (no int below it here), or no number: never asked */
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
        put(m, "-", 1);
    while (n--) {
        char c = (char)('0' + digits[n]);
        put(m, &c, 1);
    }
}

void message_bool(Message *m, int b)
{
    message_str(m, b ? "True" : "False");
}

static void sequence(Message *m, const double *x, size_t n, const char *open, const char *close, int trailing_comma)
{
    size_t i;
    message_str(m, open);
    for (i = 0; i < n; i++) {
        if (i)
            message_str(m, ", ");
        message_float(m, x[i]);
    }
    if (n == 1 && trailing_comma)
        message_str(m, ",");
    message_str(m, close);
}

void message_tuple(Message *m, const double *x, size_t n)
{
    sequence(m, x, n, "(", ")", 1);
}

void message_list(Message *m, const double *x, size_t n)
{
    sequence(m, x, n, "[", "]", 0);
}
