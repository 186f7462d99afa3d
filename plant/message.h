/* plant/message.h: the models' error messages, written as Python's f-strings write them (a float
 * by repr, a tuple of floats, an int, a bool), so that <model>_explain gives the very text the
 * Python path raises. A message is written into a caller's buffer and cut where it ends. */
#ifndef PLANT_MESSAGE_H
#define PLANT_MESSAGE_H

#include <stddef.h>

typedef struct {
    char *text;         /* NUL-terminated while size > 0 */
    size_t size;
    size_t length;      /* of the whole message (at least size: cut) */
} Message;

void message_start(Message *m, char *text, size_t size);
void message_str(Message *m, const char *s);
void message_float(Message *m, double x);                     /* repr(x): 0.001, 1e-05, -inf, nan */
void message_int(Message *m, double x);                       /* repr(int(x)) of an integral x: -1000 */
void message_bool(Message *m, int b);                         /* True, False */
void message_tuple(Message *m, const double *x, size_t n);    /* (0.5, 1.0), (2.0,) */
void message_list(Message *m, const double *x, size_t n);     /* [0.0, 0.5] */

#endif /* PLANT_MESSAGE_H */
