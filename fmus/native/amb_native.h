/* The frame every native FMU of amb-cosim shares: one instance record, the model hooks, the
 * linear algebra. frame.c holds what both FMI versions share (values, starts, checks, stepping);
 * fmi2_shell.c implements the FMI 2.0 co-simulation API and fmi3_shell.c the FMI 3.0 one on top of
 * it (an FMU is built with one of the two); each model file (rotor.c, actuator.c, ...) implements
 * the hooks; model.h, generated at build time, holds the variable table (value references, kinds,
 * start values) and the machine's numbers. Nothing here depends on the FMI version.
 *
 * Values: every Real/Float64 and Boolean by value reference in v[] (Booleans as 0/1), Strings in
 * s[]; an FMI 3.0 FMU's independent variable `time` reads the instance's time.
 * Value references are those of the pythonfmu twin, so a system swaps one for the other.
 */
#ifndef AMB_NATIVE_H
#define AMB_NATIVE_H

#include <stddef.h>

#define AMB_PI 3.14159265358979323846     /* M_PI is not C99 */

typedef unsigned int amb_vr;              /* a value reference (fmi2ValueReference, fmi3ValueReference) */
enum { AMB_OK = 0, AMB_ERROR = 3 };        /* statuses, numbered as fmi2Status and fmi3Status number them */

typedef struct Instance Instance;
struct Instance {
    double *v;                  /* Reals and Booleans by value reference */
    char **s;                   /* Strings by value reference (NULL elsewhere) */
    int initialized;
    int dirty;                  /* outputs to recompute before the next read */
    double time;                /* [s] */
    void (*emit)(Instance *c, int status, const char *msg);  /* the shell's way to the host's logger */
    void (*logger)(void);       /* the host's logger, as the shell stores it (cast back by the shell) */
    void *environment;          /* the host's environment pointer for its logger */
    char name[256];
    void *state;                /* the model's own record */
};

/* a message to the host's logger (printf format); status AMB_ERROR for an error, AMB_OK for information */
void amb_log(Instance *c, int status, const char *fmt, ...);

/* ---- hooks every model implements ---- */
extern const size_t model_state_size;  /* bytes of the model's record c->state (allocated zeroed by the shell) */
int model_init(Instance *c);            /* ExitInitializationMode: build from the parameters; 0 = refused (logged) */
int model_outputs(Instance *c);         /* write the outputs for the present state and inputs; 0 = failed (logged) */
int model_step(Instance *c, double t, double h);   /* advance by h [s] with the inputs held; 0 = failed (logged) */
int model_after_set(Instance *c, const amb_vr vr[], size_t n);  /* after a SetReal/SetBoolean once initialized */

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
