/* plant/native.h: the plant's C model (native.c) as its units share it: the struct and what can
 * fail beyond the dynamics (dynamics.h's codes). */
#ifndef PLANT_NATIVE_H
#define PLANT_NATIVE_H

#include <stddef.h>

#include "dynamics.h"
#include "native_layout.h"
#include "../fmus/c/common/platform.h"

FMUS_INTERNAL_BEGIN

/* What fails beyond the dynamics (dynamics.h's codes) */
enum {
    PLANT_NON_FINITE = 10,              /* NonFiniteStateError, as the adapter words it */
    PLANT_NEGATIVE_ROW = 11,            /* ValueError: a noise row before 0 */
    PLANT_BAD_STEP = 12,                /* ValueError: step size must be positive and finite */
    PLANT_LONG_STEP = 13,               /* ValueError: too many substeps */
    PLANT_NON_FINITE_OUTPUT = 14        /* plant_shim_advance only: the shim leaves that step to Python */
};

typedef struct {
    double parameters[PLANT_P_SIZE];    /* as plant_setup got them */
    double consts[PLANT_C_SIZE];        /* built from them */
    double state[PLANT_S_SIZE];
    double io[PLANT_IO_SIZE];           /* the piece being integrated */
    struct {                            /* what the last failure was, for plant_explain */
        DynamicsFailure dynamics;
        double time, x[8];              /* NonFiniteStateError: the piece's end, the state there */
        double row;                     /* PLANT_NEGATIVE_ROW: the index */
        double substeps;                /* PLANT_LONG_STEP */
    } failure;
} Plant;

FMUS_INTERNAL_END

#endif /* PLANT_NATIVE_H */
