/* A model that computes nothing, in the form an FMU's entry point calls (fmus/c/shim/values.h,
 * NativeModel): evaluate writes its eight outputs as zeros; it has no state. */
#define EXPORT __attribute__((visibility("default")))

EXPORT int nothing_evaluate(void *model, double t, const double *in, double *out)
{
    int i;
    (void)model; (void)t; (void)in;
    for (i = 0; i < 8; i++)
        out[i] = 0.0;
    return 0;
}
