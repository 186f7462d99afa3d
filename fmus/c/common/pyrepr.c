/* fmus common: Python's repr of a double (see pyrepr.h).
 *
 * The digits by the free-format algorithm of Steele and White as Burger and Dybvig state it
 * ("Printing Floating-Point Numbers Quickly and Accurately", 1996), on exact big integers: x is
 * f 2^e; r / s is x scaled by a power of ten, m+ / s and m- / s the distances to the midpoints
 * between x and its neighbours. Digits are generated until the rest lies within a margin (a
 * midpoint itself counts when f is even: the reader rounds a tie to the even neighbour, x); the
 * last digit is the closer one, a tie to the even digit. That is Gay's mode 0, Python's repr.
 */
#include "pyrepr.h"

#include <stdint.h>
#include <string.h>

/* x < 2^1024 scaled by at most 10^324, and a digit more: 1140 bits; 44 limbs of 32 bits */
#define LIMBS 44

typedef struct {
    int n;                  /* limbs in use (0: zero) */
    uint32_t d[LIMBS];      /* least significant first */
} Big;

static void big_set(Big *b, uint64_t v)
{
    b->n = 0;
    while (v) {
        b->d[b->n++] = (uint32_t)v;
        v >>= 32;
    }
}

static void big_mul_small(Big *b, uint32_t m)
{
    uint64_t carry = 0;
    int i;
    for (i = 0; i < b->n; i++) {
        uint64_t p = (uint64_t)b->d[i] * m + carry;
        b->d[i] = (uint32_t)p;
        carry = p >> 32;
    }
    if (carry)
        b->d[b->n++] = (uint32_t)carry;
}

static void big_shift(Big *b, int bits)
{
    int words = bits / 32, rest = bits % 32, i;
    if (!b->n)
        return;
    if (rest) {
        uint32_t carry = 0;
        for (i = 0; i < b->n; i++) {
            uint32_t next = b->d[i] >> (32 - rest);
            b->d[i] = (b->d[i] << rest) | carry;
            carry = next;
        }
        if (carry)
            b->d[b->n++] = carry;
    }
    if (words) {
        for (i = b->n - 1; i >= 0; i--)
            b->d[i + words] = b->d[i];
        for (i = 0; i < words; i++)
            b->d[i] = 0;
        b->n += words;
    }
}

static void big_mul_pow10(Big *b, int k)
{
    static const uint32_t pow10[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000,
                                     1000000000};
    for (; k >= 9; k -= 9)
        big_mul_small(b, pow10[9]);
    if (k)
        big_mul_small(b, pow10[k]);
}

static int big_cmp(const Big *a, const Big *b)
{
    int i;
    if (a->n != b->n)
        return a->n < b->n ? -1 : 1;
    for (i = a->n - 1; i >= 0; i--)
        if (a->d[i] != b->d[i])
            return a->d[i] < b->d[i] ? -1 : 1;
    return 0;
}

static void big_add(Big *out, const Big *a, const Big *b)
{
    uint64_t carry = 0;
    int i, n = a->n > b->n ? a->n : b->n;
    for (i = 0; i < n; i++) {
        uint64_t s = carry + (i < a->n ? a->d[i] : 0) + (i < b->n ? b->d[i] : 0);
        out->d[i] = (uint32_t)s;
        carry = s >> 32;
    }
    out->n = n;
    if (carry)
        out->d[out->n++] = (uint32_t)carry;
}

/* a -= b, with a >= b */
static void big_sub(Big *a, const Big *b)
{
    int64_t borrow = 0;
    int i;
    for (i = 0; i < a->n; i++) {
        int64_t s = (int64_t)a->d[i] - (i < b->n ? b->d[i] : 0) - borrow;
        borrow = s < 0;
        a->d[i] = (uint32_t)(s + (borrow ? ((int64_t)1 << 32) : 0));
    }
    while (a->n && !a->d[a->n - 1])
        a->n--;
}

/* The shortest round-trip digits of the finite x > 0 in `digits` (NUL-terminated, at most 17),
 * and where the decimal point goes: x = 0.d1 d2 ... * 10^*decpt. */
static void shortest(double x, char *digits, int *decpt)
{
    uint64_t bits, f;
    int e, even, k, n = 0, bits_of_f = 0;
    Big r, s, m_plus, m_minus, sum;
    memcpy(&bits, &x, sizeof bits);
    f = bits & (((uint64_t)1 << 52) - 1);
    e = (int)((bits >> 52) & 0x7ff);
    if (e) {
        f |= (uint64_t)1 << 52;
        e -= 1075;
    } else {
        e = -1074;
    }
    even = (f & 1) == 0;
    big_set(&r, f);
    if (e >= 0) {
        big_set(&m_minus, 1);
        big_shift(&m_minus, e);
        if (f != (uint64_t)1 << 52) {
            big_shift(&r, e + 1);
            big_set(&s, 2);
            m_plus = m_minus;
        } else {                    /* the gap below a power of two is half the gap above */
            big_shift(&r, e + 2);
            big_set(&s, 4);
            m_plus = m_minus;
            big_shift(&m_plus, 1);
        }
    } else if (e == -1074 || f != (uint64_t)1 << 52) {
        big_shift(&r, 1);
        big_set(&s, 1);
        big_shift(&s, 1 - e);
        big_set(&m_plus, 1);
        big_set(&m_minus, 1);
    } else {
        big_shift(&r, 2);
        big_set(&s, 1);
        big_shift(&s, 2 - e);
        big_set(&m_plus, 2);
        big_set(&m_minus, 1);
    }
    /* k = ceil(log10 x), estimated from the binary exponent (never too high), then fixed up */
    {
        uint64_t rest;
        for (rest = f; rest; rest >>= 1)
            bits_of_f++;
    }
    {
        double estimate = (e + bits_of_f - 1) * 0.30102999566398114 - 1e-10;
        k = (int)estimate;
        if (estimate > 0 && estimate != (double)k)
            k++;
    }
    if (k >= 0) {
        big_mul_pow10(&s, k);
    } else {
        big_mul_pow10(&r, -k);
        big_mul_pow10(&m_plus, -k);
        big_mul_pow10(&m_minus, -k);
    }
    big_add(&sum, &r, &m_plus);
    if (even ? big_cmp(&sum, &s) >= 0 : big_cmp(&sum, &s) > 0) {
        big_mul_small(&s, 10);
        k++;
    }
    *decpt = k;
    for (;;) {
        int d = 0, low, high;
        big_mul_small(&r, 10);
        big_mul_small(&m_plus, 10);
        big_mul_small(&m_minus, 10);
        while (big_cmp(&r, &s) >= 0) {
            big_sub(&r, &s);
            d++;
        }
        big_add(&sum, &r, &m_plus);
        low = even ? big_cmp(&r, &m_minus) <= 0 : big_cmp(&r, &m_minus) < 0;
        high = even ? big_cmp(&sum, &s) >= 0 : big_cmp(&sum, &s) > 0;
        if (low && high) {          /* either digit reads back: the closer, a tie to the even one */
            int half;
            big_add(&sum, &r, &r);
            half = big_cmp(&sum, &s);
            if (half > 0 || (half == 0 && (d & 1)))
                d++;
        } else if (high) {
            d++;
        }
        digits[n++] = (char)('0' + d);
        if (low || high || n == 17)
            break;
    }
    digits[n] = '\0';
    /* a last digit rounded up to ten carries into the ones before it */
    while (n > 0 && digits[n - 1] > '9') {
        digits[--n] = '\0';
        if (n == 0) {
            digits[0] = '1';
            digits[1] = '\0';
            ++*decpt;
            return;
        }
        digits[n - 1]++;
    }
}

char *fmus_repr_double(double x, char text[FMUS_REPR_SIZE])
{
    char digits[24], *p = text;
    int decpt, n, i;
    if (x != x) {
        strcpy(text, "nan");
        return text;
    }
    if (x < 0 || (x == 0 && 1 / x < 0)) {
        *p++ = '-';
        x = -x;
    }
    if (x == 0) {
        strcpy(p, "0.0");
        return text;
    }
    if (x > 1.7976931348623157e308) {
        strcpy(p, "inf");
        return text;
    }
    shortest(x, digits, &decpt);
    n = (int)strlen(digits);
    if (decpt <= -4 || decpt > 16) {         /* d.ddde+XX, as Python's 'r' format */
        int exponent = decpt - 1;
        *p++ = digits[0];
        if (n > 1) {
            *p++ = '.';
            for (i = 1; i < n; i++)
                *p++ = digits[i];
        }
        *p++ = 'e';
        *p++ = exponent < 0 ? '-' : '+';
        if (exponent < 0)
            exponent = -exponent;
        if (exponent >= 100)
            *p++ = (char)('0' + exponent / 100);
        *p++ = (char)('0' + exponent / 10 % 10);
        *p++ = (char)('0' + exponent % 10);
    } else if (decpt <= 0) {                  /* 0.000ddd */
        *p++ = '0';
        *p++ = '.';
        for (i = 0; i < -decpt; i++)
            *p++ = '0';
        for (i = 0; i < n; i++)
            *p++ = digits[i];
    } else {                                  /* ddd.ddd, or ddd00.0 */
        for (i = 0; i < decpt; i++)
            *p++ = i < n ? digits[i] : '0';
        *p++ = '.';
        if (decpt >= n)
            *p++ = '0';
        for (i = decpt; i < n; i++)
            *p++ = digits[i];
    }
    *p = '\0';
    return text;
}
