/* plant/explain.h: plant_explain (explain.c), the fifth function of the plant's C model. */
#ifndef PLANT_EXPLAIN_H
#define PLANT_EXPLAIN_H

#include <stddef.h>

#include "../fmus/c/common/platform.h"

FMUS_INTERNAL_BEGIN

/* model.h's <p>_explain: after plant_setup, plant_evaluate or plant_advance returned `code`, the
 * status and the "<exception type>: <message>" Python gives in that case. */
FMUS_MODEL_EXPORT void plant_explain(const void *model, int code, double t, double h, const double *in, int *status,
                                     char *text, size_t size);

FMUS_INTERNAL_END

#endif /* PLANT_EXPLAIN_H */
