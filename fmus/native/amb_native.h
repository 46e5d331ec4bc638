/* The frame every native FMU of amb-cosim shares: one instance record, the model hooks, the
 * linear algebra. shell.c implements the FMI 2.0 co-simulation API on top of the hooks; each
 * model file (rotor.c, actuator.c, ...) implements the hooks; model.h, generated at build time,
 * holds the variable table (value references, kinds, start values) and the machine's numbers.
 *
 * Values: every Real and Boolean by value reference in v[] (Booleans as 0/1), Strings in s[].
 * Value references are those of the pythonfmu twin, so a system swaps one for the other.
 */
#ifndef AMB_NATIVE_H
#define AMB_NATIVE_H

#include <stddef.h>

#include "fmi2Functions.h"

#define AMB_PI 3.14159265358979323846     /* M_PI is not C99 */

typedef struct Instance {
    double *v;                  /* Reals and Booleans by value reference */
    char **s;                   /* Strings by value reference (NULL elsewhere) */
    int initialized;
    int dirty;                  /* outputs to recompute before the next read */
    double time;                /* [s] */
    fmi2CallbackFunctions cb;
    char name[256];
    void *state;                /* the model's own record */
} Instance;

/* a message to the host's logger (printf format); category "error" for fmi2Error, else "info" */
void amb_log(Instance *c, fmi2Status status, const char *fmt, ...);

/* ---- hooks every model implements ---- */
extern const size_t model_state_size;  /* bytes of the model's record c->state (allocated zeroed by the shell) */
int model_init(Instance *c);            /* ExitInitializationMode: build from the parameters; 0 = refused (logged) */
int model_outputs(Instance *c);         /* write the outputs for the present state and inputs; 0 = failed (logged) */
int model_step(Instance *c, double t, double h);   /* advance by h [s] with the inputs held; 0 = failed (logged) */
int model_after_set(Instance *c, const fmi2ValueReference vr[], size_t n);  /* after a SetReal/SetBoolean once initialized */

/* ---- linear algebra (linalg.c): row-major, n x n unless stated ---- */
void la_matmul(int n, int m, int p, const double *A, const double *B, double *C);    /* C(n,p) = A(n,m) B(m,p) */
int la_expm(int n, const double *A, double *E);          /* E = exp(A); 0 = out of memory */
int la_solve(int n, double *A, double *B, int nrhs);     /* B <- A^-1 B in place (A destroyed); 0 = singular (pivot < 1e-13 max) */
int la_lstsq(int m, int n, const double *A, const double *b, double *x);  /* least squares, m >= n; 0 = no memory */

/* x as Python's repr writes it (shortest round trip, "10.0" for ten), into buf; returns buf */
const char *amb_repr(double x, char buf[32]);

/* sample count of a step h over a period Ts: k >= 1 when h is k Ts (within 1e-9), else 0 (logged) */
long amb_samples(Instance *c, double h, double Ts);

#endif
