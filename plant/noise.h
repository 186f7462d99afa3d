/* plant/noise.h: the joint noise torque's rows, the C twin of plant/noise.py (the same bits on
 * every platform: Philox4x64-10, Box-Muller with the module's own logarithm, sine and cosine). */
#ifndef PLANT_NOISE_H
#define PLANT_NOISE_H

#include "../fmus/c/common/platform.h"

FMUS_INTERNAL_BEGIN

/* Row j (an integral j >= 0) of the noise of `seed` (an integral seed >= 0) and `std` into row:
 * NoiseTorque.row(j) of plant/noise.py. */
FMUS_MODEL_EXPORT void plant_noise_row(double seed, double std, double j, double row[4]);

FMUS_INTERNAL_END

#endif /* PLANT_NOISE_H */
