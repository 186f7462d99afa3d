/* A test host of plant/noise.c: for each line "SEED STD J" on stdin (the bits of three doubles in
 * hexadecimal) it prints the bits of the row's four doubles. Built for Linux and with mingw-w64
 * for Windows (run under wine), so the test compares both platforms' bits with Python's. */
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "../../../plant/noise.h"

static double from_hex(const char *s)
{
    uint64_t bits = 0;
    double x;
    for (; *s; s++) {
        int c = *s, v = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
        if (v < 0)
            break;
        bits = bits << 4 | (uint64_t)v;
    }
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void put_hex(double x)
{
    uint64_t bits;
    char text[17];
    int i;
    memcpy(&bits, &x, sizeof bits);
    for (i = 15; i >= 0; i--, bits >>= 4)
        text[i] = "0123456789abcdef"[bits & 15];
    text[16] = '\0';
    fputs(text, stdout);
}

int main(void)
{
    char seed[32], std[32], j[32];
    while (scanf("%31s %31s %31s", seed, std, j) == 3) {
        double row[4];
        int i;
        plant_noise_row(from_hex(seed), from_hex(std), from_hex(j), row);
        for (i = 0; i < 4; i++) {
            put_hex(row[i]);
            fputs(i < 3 ? " " : "\n", stdout);
        }
    }
    return 0;
}
