/* fmus standalone: doStep, as AdapterSlave.do_step takes it.
 *
 * A step starts at the FMU's own time (currentCommunicationPoint must be within the table's
 * relative time_tolerance of it), and the time advances as fmus/runtime/clock.py's Clock does,
 * base + count * h, so that it equals a master's start + k * h bit for bit. Refused (an error,
 * nothing changed): a step in the error state, outside Step Mode, of a size that is not positive
 * and finite or too small to advance the time, at another time. A model's failure ends the step
 * with its explain status (FMUS_DISCARD for the adapter's discard types) at the step's start; a
 * non-finite output after it is an error at its end.
 */
#ifndef FMUS_STANDALONE_STEP_H
#define FMUS_STANDALONE_STEP_H

#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* 1 if the step from `point` by h was taken, else 0 (the failure logged and reported). */
int fmus_do_step(Instance *instance, double point, double h);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_STEP_H */
