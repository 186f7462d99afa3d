/* Reads doubles as 16 hex digits of their bits, one a line, and prints fmus_repr_double of each:
 * the test compares the lines with Python's repr. */
#include "../../../../fmus/c/common/pyrepr.h"

#include <stdio.h>
#include <string.h>

int main(void)
{
    char line[64], text[FMUS_REPR_SIZE];
    while (fgets(line, sizeof line, stdin)) {
        unsigned long long bits = 0;
        double x;
        const char *p;
        for (p = line; *p && *p != '\n' && *p != '\r'; p++)
            bits = bits * 16 + (unsigned)(*p <= '9' ? *p - '0' : *p - 'a' + 10);
        memcpy(&x, &bits, sizeof x);
        printf("%s\n", fmus_repr_double(x, text));
    }
    return 0;
}
