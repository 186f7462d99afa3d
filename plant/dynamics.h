/* plant/dynamics.h: the plant's hot path in C, the twin of plant/dynamics.py's accelerations (Eq. 3
 * with the implicit interaction-force solve) and of plant/integrators.py's rk4, on the constants
 * of plant/native_layout.h (PLANT_C_*). Each fails exactly where the Python raises, with a code
 * and what explains it in a DynamicsFailure. */
#ifndef PLANT_DYNAMICS_H
#define PLANT_DYNAMICS_H

#include "../fmus/c/common/platform.h"

FMUS_INTERNAL_BEGIN

/* What the dynamics raise in Python */
enum {
    DYNAMICS_OK = 0,
    DYNAMICS_FORCE_SOLVE = 1,       /* ForceSolveError: Newton did not converge */
    DYNAMICS_MATH_DOMAIN = 2,       /* ValueError: math domain error (math.sin of an infinity) */
    DYNAMICS_OVERFLOW = 3,          /* OverflowError: (34, 'Numerical result out of range'): x ** 2 */
    DYNAMICS_INFINITE_INT = 4,      /* OverflowError: cannot convert float infinity to integer */
    DYNAMICS_NAN_INT = 5            /* ValueError: cannot convert float NaN to integer */
};

/* ForceSolveError's values */
typedef struct {
    double mass, ax, ay, theta[4], omega[4];
} DynamicsFailure;

/* accelerations: alpha[4], F[4] and the load acceleration a[2] (with *solved = 1; 0 without a
 * load) at the state x[8] under the torque tau[4]; `guess` (or 0) is where Newton starts. */
int dynamics_accelerations(const double *c, const double *x, const double *tau, double mass, const double *guess,
                           double *alpha, double *F, double *a, int *solved, DynamicsFailure *failure);

/* rk4 on [a, b] on io (PLANT_IO_*: x in and out, the guess in and out, F at b out: the forces at
 * the end with the guess reached). */
int dynamics_rk4_piece(const double *c, double *io, DynamicsFailure *failure);

/* The forces F at io's x (DualArmModel.forces), into io's F. */
int dynamics_forces(const double *c, double *io, DynamicsFailure *failure);

/* Python's x ** 2 (libm's pow: it differs from x * x in the last bit for about one x in a
 * thousand): DYNAMICS_OVERFLOW where a finite x squares to an infinity. */
int dynamics_square(double x, double *square);

FMUS_INTERNAL_END

#endif /* PLANT_DYNAMICS_H */
