/* A C host of the three models' C (the contract of fmus/c/standalone/model.h) without Python: it
 * reads each model's parameter values from stdin (a line each, plant, controller, trajectory: the
 * bits of the doubles in hexadecimal), runs the closed loop for N steps of h (the trajectory, the
 * controller evaluated and advanced, the plant advanced), copies a model's memory as an FMU state
 * does, makes each model fail and explain itself (into buffers too small as well), and prints the
 * final states and outputs as bits. The test runs it under valgrind and compares the bits with the
 * same loop in Python. */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

size_t plant_size(void);
int plant_setup(void *model, const double *parameters, int keep_state);
int plant_evaluate(void *model, double t, const double *in, double *out);
int plant_advance(void *model, double t, double h, double end, const double *in, double *out);
void plant_explain(const void *model, int code, double t, double h, const double *in, int *status, char *text,
                   size_t size);
double *plant_state(void *model);
size_t controller_size(void);
int controller_setup(void *model, const double *parameters, int keep_state);
int controller_evaluate(void *model, double t, const double *in, double *out);
int controller_advance(void *model, double t, double h, double end, const double *in, double *out);
void controller_explain(const void *model, int code, double t, double h, const double *in, int *status,
                        char *text, size_t size);
double *controller_state(void *model);
size_t trajectory_size(void);
int trajectory_setup(void *model, const double *parameters, int keep_state);
int trajectory_evaluate(void *model, double t, const double *in, double *out);
void trajectory_explain(const void *model, int code, double t, double h, const double *in, int *status,
                        char *text, size_t size);

static int read_line(double *values, int max)
{
    char word[32];
    int n = 0, c;
    while (n < max && scanf("%31s", word) == 1) {
        uint64_t bits = strtoull(word, 0, 16);
        memcpy(values + n++, &bits, sizeof bits);
        c = getchar();
        if (c == '\n' || c == EOF)
            break;
    }
    return n;
}

static void print_bits(const char *what, const double *x, int n)
{
    int i;
    printf("%s", what);
    for (i = 0; i < n; i++) {
        uint64_t bits;
        memcpy(&bits, x + i, sizeof bits);
        printf(" %016llx", (unsigned long long)bits);
    }
    printf("\n");
}

static void explain_all(void (*explain)(const void *, int, double, double, const double *, int *, char *, size_t),
                        const void *model, int code, double t, double h, const double *in)
{
    char text[1024], tiny[6];
    int status;
    explain(model, code, t, h, in, &status, text, sizeof text);
    printf("%d %s\n", status, text);
    explain(model, code, t, h, in, &status, tiny, sizeof tiny);      /* cut, still a string */
    explain(model, code, t, h, in, &status, tiny, 0);                /* nothing written */
    if (strlen(tiny) > 5)
        printf("not cut\n");
}

int main(int argc, char **argv)
{
    double pp[64], cp[64], tp[64], ref[15], cin[16], cout[32], pin[5], pout[24], t, h = 1e-3;
    void *plant, *controller, *trajectory, *saved;
    int steps = argc > 1 ? atoi(argv[1]) : 300, k, i, code;
    read_line(pp, 64);
    read_line(cp, 64);
    read_line(tp, 64);
    plant = calloc(1, plant_size());
    controller = calloc(1, controller_size());
    trajectory = calloc(1, trajectory_size());
    saved = malloc(plant_size());
    if (plant_setup(plant, pp, 0) || controller_setup(controller, cp, 0) || trajectory_setup(trajectory, tp, 0))
        return 2;
    for (k = 0; k < steps; k++) {
        t = k * h;
        if (trajectory_evaluate(trajectory, t, 0, ref))
            return 3;
        for (i = 0; i < 8; i++) {
            cin[i] = ref[i];
            cin[8 + i] = plant_state(plant)[i];
        }
        if (controller_evaluate(controller, t, cin, cout) || controller_advance(controller, t, h, t + h, cin, cout))
            return 4;
        for (i = 0; i < 4; i++)
            pin[i] = cout[i];
        pin[4] = ref[14];
        if (k == steps / 2)
            memcpy(saved, plant, plant_size());                      /* an FMU state */
        if (plant_advance(plant, t, h, (k + 1) * h, pin, pout))
            return 5;
    }
    print_bits("plant", plant_state(plant), 15);
    print_bits("controller", controller_state(controller), 8);
    print_bits("outputs", pout, 24);
    memcpy(plant, saved, plant_size());                              /* restored */
    if (plant_evaluate(plant, (steps / 2) * h, 0, pout))
        return 6;
    print_bits("restored", pout, 24);
    code = plant_advance(plant, 0.0, -1.0, 0.0, pin, pout);
    explain_all(plant_explain, plant, code, 0.0, -1.0, pin);
    code = plant_evaluate(plant, -1.0, 0, pout);
    explain_all(plant_explain, plant, code, -1.0, 0.0, pin);
    cin[0] = strtod("nan", 0);                                      /* e[0] not finite */
    code = controller_evaluate(controller, 0.0, cin, cout);
    explain_all(controller_explain, controller, code, 0.0, 0.0, cin);
    code = trajectory_evaluate(trajectory, -1.0, 0, ref);
    explain_all(trajectory_explain, trajectory, code, -1.0, 0.0, 0);
    free(plant);
    free(controller);
    free(trajectory);
    free(saved);
    return 0;
}
