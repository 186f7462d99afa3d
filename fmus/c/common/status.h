/* fmus common: the FMI statuses, the same numbers in FMI 2.0 and 3.0 (fmi2OK .. fmi2Fatal,
 * fmi3OK .. fmi3Fatal), for C that includes neither version's headers (the models, the layer's
 * core) or that keeps a status in an int. */
#ifndef FMUS_COMMON_STATUS_H
#define FMUS_COMMON_STATUS_H

#define FMUS_OK 0
#define FMUS_WARNING 1
#define FMUS_DISCARD 2
#define FMUS_ERROR 3
#define FMUS_FATAL 4

#endif /* FMUS_COMMON_STATUS_H */
