/* Native twin of the position-controller FMU (fmus/slaves/controller.py over
 * components/controllers/position.py): every design of the machine's controllers.toml, as its
 * continuous 4 x 4 realization (A, B, C, D) generated into model.h, selected by the String
 * parameter `design` and discretized at initialization at the sample period Ts by `method`
 * (tustin/bilinear, euler, backward_diff: the generalized bilinear transform; zoh: the matrix
 * exponential), as scipy's cont2discrete does.
 *
 *   i_ref[k] = -gain (Cd x[k] + Dd y[k]),   x[k+1] = Ad x[k] + Bd y[k]
 *
 * y [m] sensor displacements, i_ref [A], channels 1x, 2x, 1y, 2y. Each doStep spans a whole
 * number of samples (the input held over them). At initialization the state is put where the
 * output is u0 at rest with y = 0 (least squares on the continuous [A; C] x = [0; -u0/gain],
 * rows scaled), which needs integral action for a nonzero u0.
 *
 * model.h: NDES, NXMAX, DES_NAME[], DES_NX[], DES_AOFF[] (offset of A in DES_A), DES_OFFSET[] (of B, C
 * in DES_B, DES_C: 4 times the states before),
 * DES_D (16 per design).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

#define NXA (NXMAX > 0 ? NXMAX : 1)

typedef struct {
    int nx;
    double Ts, gain;
    double Ad[NXA * NXA], Bd[NXA * 4], Cd[4 * NXA], Dd[16];
    double x[NXA];
} Controller;

const size_t model_state_size = sizeof(Controller);

/* generalized bilinear transform with weight alpha (0 euler, 0.5 tustin, 1 backward_diff) */
static int gbt(Controller *k, int d, double alpha) {
    int n = k->nx;
    const double *A = DES_A + DES_AOFF[d], *B = DES_B + 4 * DES_OFFSET[d],
                 *C = DES_C + 4 * DES_OFFSET[d], *D = DES_D + 16 * d;
    double T = k->Ts;
    double *ima = (double *)malloc(sizeof(double) * (n * n + n * (n + 4) + 4 * n + 1));
    if (!ima) return 0;
    double *rhs = ima + n * n, *imaT = rhs + n * (n + 4);
    /* ima = I - alpha T A; [Ad | Bd] = ima^-1 [I + (1 - alpha) T A | T B] */
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) {
            double a = A[i * n + j];
            ima[i * n + j] = (i == j) - alpha * T * a;
            rhs[i * (n + 4) + j] = (i == j) + (1.0 - alpha) * T * a;
        }
        for (int j = 0; j < 4; j++) rhs[i * (n + 4) + n + j] = T * B[i * 4 + j];
    }
    double *lu = (double *)malloc(sizeof(double) * n * n);
    if (!lu) { free(ima); return 0; }
    memcpy(lu, ima, sizeof(double) * n * n);
    if (!la_solve(n, lu, rhs, n + 4)) { free(lu); free(ima); return -1; }
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) k->Ad[i * n + j] = rhs[i * (n + 4) + j];
        for (int j = 0; j < 4; j++) k->Bd[i * 4 + j] = rhs[i * (n + 4) + n + j];
    }
    /* Cd = C ima^-1: solve ima^T Cd^T = C^T */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) lu[i * n + j] = ima[j * n + i];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < 4; j++) imaT[i * 4 + j] = C[j * n + i];
    if (!la_solve(n, lu, imaT, 4)) { free(lu); free(ima); return -1; }
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < n; j++) k->Cd[i * n + j] = imaT[j * 4 + i];
    /* Dd = D + alpha C Bd */
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            double s = D[i * 4 + j];
            for (int l = 0; l < n; l++) s += alpha * C[i * n + l] * k->Bd[l * 4 + j];
            k->Dd[i * 4 + j] = s;
        }
    free(lu);
    free(ima);
    return 1;
}

/* zero-order hold: expm([[A, B], [0, 0]] Ts) */
static int zoh(Controller *k, int d) {
    int n = k->nx, m = n + 4;
    const double *A = DES_A + DES_AOFF[d], *B = DES_B + 4 * DES_OFFSET[d], *C = DES_C + 4 * DES_OFFSET[d],
                 *D = DES_D + 16 * d;
    double *Z = (double *)calloc((size_t)2 * m * m, sizeof(double));
    if (!Z) return 0;
    double *E = Z + m * m;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) Z[i * m + j] = A[i * n + j] * k->Ts;
        for (int j = 0; j < 4; j++) Z[i * m + n + j] = B[i * 4 + j] * k->Ts;
    }
    if (!la_expm(m, Z, E)) { free(Z); return 0; }
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) k->Ad[i * n + j] = E[i * m + j];
        for (int j = 0; j < 4; j++) k->Bd[i * 4 + j] = E[i * m + n + j];
    }
    memcpy(k->Cd, C, sizeof(double) * 4 * n);
    memcpy(k->Dd, D, sizeof(double) * 16);
    free(Z);
    return 1;
}

/* the rest state for the output u0 (PositionController.set_steady) */
static int steady(Instance *c, Controller *k, int d) {
    int n = k->nx;
    double target[4], tmax = 0.0, g = k->gain != 0.0 ? k->gain : 1.0;
    for (int j = 0; j < 4; j++) {
        target[j] = -c->v[VR_u0_1x + j] / g;
        if (fabs(target[j]) > tmax) tmax = fabs(target[j]);
    }
    memset(k->x, 0, sizeof k->x);
    if (n == 0) return 1;
    const double *A = DES_A + DES_AOFF[d], *C = DES_C + 4 * DES_OFFSET[d];
    int rows = n + 4;
    double *M = (double *)malloc(sizeof(double) * (rows * n + rows));
    if (!M) { amb_log(c, AMB_ERROR, "out of memory"); return 0; }
    double *b = M + rows * n;
    for (int i = 0; i < rows; i++) {
        const double *row = i < n ? A + i * n : C + (i - n) * n;
        double s = 0.0;
        for (int j = 0; j < n; j++) s += row[j] * row[j];
        s = 1.0 / fmax(sqrt(s), 1e-300);
        for (int j = 0; j < n; j++) M[i * n + j] = row[j] * s;
        b[i] = (i < n ? 0.0 : target[i - n]) * s;
    }
    int ok = la_lstsq(rows, n, M, b, k->x);
    free(M);
    if (!ok) { amb_log(c, AMB_ERROR, "out of memory"); return 0; }
    double xmax = 0.0, eC = 0.0, eA = 0.0;
    for (int i = 0; i < n; i++) xmax = fmax(xmax, fabs(k->x[i]));
    for (int i = 0; i < 4; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += k->Cd[i * n + j] * k->x[j];
        eC = fmax(eC, fabs(s - target[i]));
    }
    for (int i = 0; i < n; i++) {
        double s = -k->x[i];
        for (int j = 0; j < n; j++) s += k->Ad[i * n + j] * k->x[j];
        eA = fmax(eA, fabs(s));
    }
    if (eC > 1e-9 * fmax(1.0, tmax) || eA > 1e-9 * fmax(1.0, xmax)) {
        amb_log(c, AMB_ERROR, "%s: the controller cannot hold a nonzero output at rest (no integral action)", c->name);
        return 0;
    }
    return 1;
}

int model_init(Instance *c) {
    Controller *k = (Controller *)c->state;
    char b1[32];
    const char *name = c->s[VR_design] ? c->s[VR_design] : "", *method = c->s[VR_method] ? c->s[VR_method] : "";
    int d = -1;
    for (int i = 0; i < NDES; i++) if (strcmp(name, DES_NAME[i]) == 0) d = i;
    if (d < 0) {
        char known[512] = "";
        for (int i = 0; i < NDES; i++) {
            strncat(known, i ? ", " : "", sizeof known - strlen(known) - 1);
            strncat(known, DES_NAME[i], sizeof known - strlen(known) - 1);
        }
        amb_log(c, AMB_ERROR, "%s: unknown controller design '%s'; known: %s", c->name, name, known);
        return 0;
    }
    k->Ts = c->v[VR_Ts];
    k->gain = c->v[VR_gain];
    k->nx = DES_NX[d];
    if (!(k->Ts > 0)) {
        amb_log(c, AMB_ERROR, "%s: sample period Ts must be positive, got %s", c->name, amb_repr(k->Ts, b1));
        return 0;
    }
    int r;
    if (!strcmp(method, "tustin") || !strcmp(method, "bilinear")) r = gbt(k, d, 0.5);
    else if (!strcmp(method, "euler")) r = gbt(k, d, 0.0);
    else if (!strcmp(method, "backward_diff")) r = gbt(k, d, 1.0);
    else if (!strcmp(method, "zoh")) r = zoh(k, d);
    else {
        amb_log(c, AMB_ERROR, "%s: unknown discretization method '%s' (native: tustin, bilinear, euler, backward_diff, zoh)",
                c->name, method);
        return 0;
    }
    if (r <= 0) {
        amb_log(c, AMB_ERROR, r < 0 ? "%s: the design cannot be discretized at Ts (singular I - A Ts/2)" : "%s: out of memory",
                c->name);
        return 0;
    }
    return steady(c, k, d);
}

int model_outputs(Instance *c) {
    Controller *k = (Controller *)c->state;
    const double *y = c->v + VR_y_1x;
    for (int i = 0; i < 4; i++) {
        double s = 0.0;
        for (int j = 0; j < k->nx; j++) s += k->Cd[i * k->nx + j] * k->x[j];
        for (int j = 0; j < 4; j++) s += k->Dd[i * 4 + j] * y[j];
        c->v[VR_i_ref_1x + i] = -k->gain * s;
    }
    return 1;
}

int model_step(Instance *c, double t, double h) {
    Controller *k = (Controller *)c->state;
    const double *y = c->v + VR_y_1x;
    double nx[NXA];
    (void)t;
    long steps = amb_samples(c, h, k->Ts);
    if (!steps) return 0;
    int n = k->nx;
    for (long s = 0; s < steps; s++) {
        for (int i = 0; i < n; i++) {
            double a = 0.0;
            for (int j = 0; j < n; j++) a += k->Ad[i * n + j] * k->x[j];
            for (int j = 0; j < 4; j++) a += k->Bd[i * 4 + j] * y[j];
            nx[i] = a;
        }
        memcpy(k->x, nx, sizeof(double) * n);
    }
    return 1;
}

/* the gain is tunable */
int model_after_set(Instance *c, const amb_vr vr[], size_t n) {
    (void)vr; (void)n;
    ((Controller *)c->state)->gain = c->v[VR_gain];
    return 1;
}
