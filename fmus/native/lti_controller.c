/* A discrete LTI controller as a native FMU (amb-cosim export-controller --native), the twin of
 * the pythonfmu slave fmus/slaves/lti_controller.py:
 *
 *   x[k+1] = A x[k] + B u[k],   y[k] = gain (C x[k] + D u[k])
 *
 * Each doStep spans a whole number of samples DT (the inputs held over them). At the end of
 * initialization the state is put at the equilibrium x = A x + B u0 of the constant inputs u0
 * (the u0_* parameters; 0 = at rest); an integrator driven by a nonzero u0 has none and
 * initialization fails. The design is the generated model.h (NX, NU, NY, DT, A_, B_, C_, D_);
 * value references: the inputs from FIRST_IN, the outputs from FIRST_OUT, each consecutive; gain, then
 * the u0_* right after it.
 */
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

#define FIRST_U0 (VR_gain + 1)
#define NXA (NX > 0 ? NX : 1)

typedef struct { double x[NXA]; } Lti;

const size_t model_state_size = sizeof(Lti);

/* x = A x + B u0, i.e. (I - A) x = B u0 */
int model_init(Instance *c) {
    Lti *s = (Lti *)c->state;
    double M[NXA * NXA];
    int any = 0;
    for (int j = 0; j < NU; j++) any |= c->v[FIRST_U0 + j] != 0.0;
    memset(s->x, 0, sizeof s->x);
    if (!any || NX == 0) return 1;
    for (int i = 0; i < NX; i++) {
        double b = 0.0;
        for (int j = 0; j < NX; j++) M[i * NX + j] = (i == j ? 1.0 : 0.0) - A_[i * NXA + j];
        for (int j = 0; j < NU; j++) b += B_[i * NU + j] * c->v[FIRST_U0 + j];
        s->x[i] = b;
    }
    if (!la_solve(NX, M, s->x, 1)) {
        amb_log(c, AMB_ERROR, "the controller has no steady state for this input (integral action on a nonzero input)");
        return 0;
    }
    return 1;
}

int model_outputs(Instance *c) {
    Lti *s = (Lti *)c->state;
    for (int i = 0; i < NY; i++) {
        double a = 0.0;
        for (int j = 0; j < NX; j++) a += C_[i * NXA + j] * s->x[j];
        for (int j = 0; j < NU; j++) a += D_[i * NU + j] * c->v[FIRST_IN + j];
        c->v[FIRST_OUT + i] = c->v[VR_gain] * a;
    }
    return 1;
}

int model_step(Instance *c, double t, double h) {
    Lti *s = (Lti *)c->state;
    double nx[NXA];
    (void)t;
    long k = amb_samples(c, h, DT);
    if (!k) return 0;
    for (long n = 0; n < k; n++) {
        for (int i = 0; i < NX; i++) {
            double a = 0.0;
            for (int j = 0; j < NX; j++) a += A_[i * NXA + j] * s->x[j];
            for (int j = 0; j < NU; j++) a += B_[i * NU + j] * c->v[FIRST_IN + j];
            nx[i] = a;
        }
        for (int i = 0; i < NX; i++) s->x[i] = nx[i];
    }
    return 1;
}

/* the gain is tunable, u0_* are fixed */
int model_after_set(Instance *c, const amb_vr vr[], size_t n) {
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= FIRST_U0 && vr[i] < FIRST_U0 + NU) {
            amb_log(c, AMB_ERROR, "u0_* are fixed parameters");
            return 0;
        }
    return 1;
}
