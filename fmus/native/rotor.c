/* Native twin of the rotor FMU (fmus/slaves/rotor.py over components/rotor.py and
 * components/retainer.py): the modal rotor of Lantto (1999) Eq 8 without bearing stiffness,
 * stepped by the exact zero-order-hold discretization at the step's speed.
 *
 * State x = [q_X, q_Y, q'_X, q'_Y] (4 NM), augmented with (cos beta, sin beta) so the unbalance
 * forcing Omega^2 (cos b U_X - sin b U_Y, sin b U_X + cos b U_Y) is integrated exactly; inputs
 * held over a step: the bearing forces F + Fd (+ the retainer contact force at the step's start)
 * and gravity. Phi, Gam = blocks of expm([[Aa h, Ba h], [0, 0]]) at (Omega, h), kept in a small
 * cache (a constant speed costs one matrix exponential per step size); with omega_resolution > 0
 * the speed of the discretization is rounded to that grid (beta always integrates the exact
 * speed). Units SI; channels 1x, 2x, 1y, 2y; forces positive along +x/+y.
 *
 * model.h holds the machine's modal data: NM, NPL, M_, K_, D_, G_ (NM x NM), BB_ (NM x 2),
 * BBAL_ (NM x NPL), CS_ (2 x NM), MG_ (gravity modal mass), VR_UNB / VR_UNB_PH per plane.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

#define N (4 * NM)              /* state */
#define NA (N + 2)              /* augmented with cos, sin beta */
#define NZ (NA + 5)             /* with the held inputs F (4) and gravity (1) */
#define NCACHE 8

typedef struct {
    double omega, h;            /* speed [rad/s] of the discretization, step [s]; h = 0: empty */
    double Phi[NA * NA], Gam[NA * 5];
} Disc;

typedef struct {
    double x[N];
    double omega, beta;
    double grav[2];
    double UX[NM], UY[NM];
    double clearance, radius, stiffness, damping, friction;
    double wres;
    Disc cache[NCACHE];
    int next;                   /* the entry the next new discretization replaces */
    double Z[NZ * NZ], E[NZ * NZ], Aa[NA * NA], Ba[NA * 5];
} Rotor;

const size_t model_state_size = sizeof(Rotor);

/* continuous A (N x N) and B (N x 4) at speed w (RotorModel.state_space), augmented with the
 * unbalance forcing and the rotation of (cos beta, sin beta), into Aa (NA x NA), Ba (NA x 5) */
static void continuous(Rotor *r, double w) {
    const int n = NM;
    double *Aa = r->Aa, *Ba = r->Ba;
    memset(Aa, 0, sizeof r->Aa);
    memset(Ba, 0, sizeof r->Ba);
    for (int i = 0; i < 2 * n; i++) Aa[i * NA + 2 * n + i] = 1.0;
    for (int p = 0; p < 2; p++)             /* plane X (rows 2n..3n), plane Y (3n..4n) */
        for (int i = 0; i < n; i++) {
            int row = (2 + p) * n + i;
            double mi = 1.0 / M_[i];
            double sgn = p == 0 ? 1.0 : -1.0;
            /* -M^-1 [K, w D; -w D, K] q  and  -M^-1 [D, w G; -w G, D] q' */
            Aa[row * NA + p * n + i] -= mi * K_[i];
            Aa[row * NA + (1 - p) * n + i] -= mi * sgn * w * D_[i];
            Aa[row * NA + (2 + p) * n + i] -= mi * D_[i];
            for (int j = 0; j < n; j++) Aa[row * NA + (3 - p) * n + j] -= mi * sgn * w * G_[i * n + j];
            Ba[row * 5 + 2 * p] = mi * BB_[i * 2];
            Ba[row * 5 + 2 * p + 1] = mi * BB_[i * 2 + 1];
            Ba[row * 5 + 4] = mi * MG_[i] * r->grav[p];
        }
    double w2 = w * w;
    for (int i = 0; i < n; i++) {
        double mi = 1.0 / M_[i];
        Aa[(2 * n + i) * NA + N] = w2 * mi * r->UX[i];
        Aa[(2 * n + i) * NA + N + 1] = -w2 * mi * r->UY[i];
        Aa[(3 * n + i) * NA + N] = w2 * mi * r->UY[i];
        Aa[(3 * n + i) * NA + N + 1] = w2 * mi * r->UX[i];
    }
    Aa[N * NA + N + 1] = -w;
    Aa[(N + 1) * NA + N] = w;
}

/* (Phi, Gam) at the present speed (on the omega_resolution grid if set) and step h */
static Disc *discretization(Instance *c, double h) {
    Rotor *r = (Rotor *)c->state;
    double w = r->omega;
    if (r->wres > 0.0) w = nearbyint(w / r->wres) * r->wres;     /* Python's round: half to even */
    for (int i = 0; i < NCACHE; i++)
        if (r->cache[i].h == h && r->cache[i].omega == w) return &r->cache[i];
    continuous(r, w);
    memset(r->Z, 0, sizeof r->Z);
    for (int i = 0; i < NA; i++) {
        for (int j = 0; j < NA; j++) r->Z[i * NZ + j] = r->Aa[i * NA + j] * h;
        for (int j = 0; j < 5; j++) r->Z[i * NZ + NA + j] = r->Ba[i * 5 + j] * h;
    }
    if (!la_expm(NZ, r->Z, r->E)) {
        amb_log(c, AMB_ERROR, "out of memory discretizing the rotor");
        return NULL;
    }
    Disc *d = &r->cache[r->next];
    r->next = (r->next + 1) % NCACHE;
    for (int i = 0; i < NA; i++) {
        memcpy(d->Phi + i * NA, r->E + i * NZ, sizeof(double) * NA);
        memcpy(d->Gam + i * 5, r->E + i * NZ + NA, sizeof(double) * 5);
    }
    d->omega = w;
    d->h = h;
    return d;
}

/* [y(4), p(4), v(4)] at the present state: C_S q, B_b^T q, B_b^T q' per plane */
static void rotor_outputs(const Rotor *r, double out[12]) {
    for (int p = 0; p < 2; p++)
        for (int k = 0; k < 2; k++) {
            double y = 0.0, pp = 0.0, vv = 0.0;
            for (int i = 0; i < NM; i++) {
                y += CS_[k * NM + i] * r->x[p * NM + i];
                pp += BB_[i * 2 + k] * r->x[p * NM + i];
                vv += BB_[i * 2 + k] * r->x[(2 + p) * NM + i];
            }
            out[2 * p + k] = y;
            out[4 + 2 * p + k] = pp;
            out[8 + 2 * p + k] = vv;
        }
}

/* retainer contact (components/retainer.py): force per channel [N] and flag per end */
static void contact(const Rotor *r, const double out[12], double F[4], double flags[2]) {
    F[0] = F[1] = F[2] = F[3] = 0.0;
    flags[0] = flags[1] = 0.0;
    if (r->clearance <= 0.0) return;
    const double *p = out + 4, *v = out + 8;
    for (int end = 0; end < 2; end++) {
        double x = p[end], y = p[end + 2];
        double rr = hypot(x, y);
        if (rr < r->clearance) continue;
        flags[end] = 1.0;
        if (r->stiffness <= 0.0) continue;
        double nx = x / rr, ny = y / rr;
        double vn = v[end] * nx + v[end + 2] * ny;
        double fn = r->stiffness * (rr - r->clearance) + r->damping * (vn > 0.0 ? vn : 0.0);
        double vt = -v[end] * ny + v[end + 2] * nx + r->omega * r->radius;
        double ft = -r->friction * fn * tanh(vt / 1e-3);
        F[end] += -fn * nx - ft * ny;
        F[end + 2] += -fn * ny + ft * nx;
    }
}

/* levitated static state (RotorModel.static_deflection): K q + circulatory q = B_b F + m_g g,
 * C_S q = 0, solved for q (2 NM) and F (4); velocities zero */
static int levitate(Instance *c) {
    Rotor *r = (Rotor *)c->state;
    const int n = NM, m = 2 * NM + 4;
    double *A = (double *)calloc((size_t)m * m, sizeof(double));
    double *b = (double *)calloc((size_t)m, sizeof(double));
    double *s = (double *)calloc((size_t)m, sizeof(double));
    int ok = A && b && s;
    if (ok) {
        for (int p = 0; p < 2; p++)
            for (int i = 0; i < n; i++) {
                int row = p * n + i;
                A[row * m + p * n + i] = K_[i];
                A[row * m + (1 - p) * n + i] = (p == 0 ? 1.0 : -1.0) * r->omega * D_[i];
                A[row * m + 2 * n + 2 * p] = -BB_[i * 2];
                A[row * m + 2 * n + 2 * p + 1] = -BB_[i * 2 + 1];
                b[row] = MG_[i] * r->grav[p];
            }
        for (int p = 0; p < 2; p++)
            for (int k = 0; k < 2; k++)
                for (int i = 0; i < n; i++) A[(2 * n + 2 * p + k) * m + p * n + i] = CS_[k * n + i];
        /* LU where the system is regular (as the twin), else least squares */
        double *lu = (double *)malloc(sizeof(double) * m * m);
        ok = lu != NULL;
        if (ok) {
            memcpy(lu, A, sizeof(double) * m * m);
            memcpy(s, b, sizeof(double) * m);
            if (!la_solve(m, lu, s, 1)) ok = la_lstsq(m, m, A, b, s);
            free(lu);
        }
    }
    if (ok) {
        memset(r->x, 0, sizeof r->x);
        memcpy(r->x, s, sizeof(double) * 2 * n);
    } else {
        amb_log(c, AMB_ERROR, "out of memory");
    }
    free(A); free(b); free(s);
    return ok;
}

int model_init(Instance *c) {
    Rotor *r = (Rotor *)c->state;
    const double *v = c->v;
    double a = v[VR_gravity_angle] * (AMB_PI / 180.0);
    r->grav[0] = v[VR_g] * cos(a);
    r->grav[1] = v[VR_g] * sin(a);
    for (int i = 0; i < NM; i++) {
        double ux = 0.0, uy = 0.0;
        for (int k = 0; k < NPL; k++) {
            double ph = v[VR_UNB_PH[k]] * (AMB_PI / 180.0);
            ux += BBAL_[i * NPL + k] * v[VR_UNB[k]] * cos(ph);
            uy += BBAL_[i * NPL + k] * v[VR_UNB[k]] * sin(ph);
        }
        r->UX[i] = ux;
        r->UY[i] = uy;
    }
    r->clearance = v[VR_retainer_clearance];
    r->stiffness = v[VR_retainer_stiffness];
    r->damping = v[VR_retainer_damping];
    r->friction = v[VR_retainer_friction];
    r->radius = v[VR_retainer_radius];
    r->wres = v[VR_omega_resolution];
    r->omega = v[VR_Omega];
    r->beta = 0.0;
    memset(r->x, 0, sizeof r->x);
    for (int i = 0; i < NCACHE; i++) r->cache[i].h = 0.0;          /* the data changed: no discretization is valid */
    r->next = 0;
    if (v[VR_start_levitated] != 0.0 && !levitate(c)) return 0;
    return 1;
}

int model_outputs(Instance *c) {
    Rotor *r = (Rotor *)c->state;
    double out[12], F[4], flags[2];
    rotor_outputs(r, out);
    contact(r, out, F, flags);
    for (int k = 0; k < 4; k++) {
        c->v[VR_y_1x + k] = out[k] * c->v[VR_sensor_gain_1x + k];     /* sensitivity factor (K_out) */
        c->v[VR_p_1x + k] = out[4 + k];
        c->v[VR_v_1x + k] = out[8 + k];
    }
    c->v[VR_beta] = r->beta;
    c->v[VR_contact_1] = flags[0];
    c->v[VR_contact_2] = flags[1];
    return 1;
}

int model_step(Instance *c, double t, double h) {
    Rotor *r = (Rotor *)c->state;
    (void)t;
    r->omega = c->v[VR_Omega];
    Disc *d = discretization(c, h);
    if (!d) return 0;
    double u[5], xa[NA], nx[NA];
    for (int k = 0; k < 4; k++) u[k] = c->v[VR_F_1x + k] + c->v[VR_Fd_1x + k];
    if (r->clearance > 0.0 && r->stiffness > 0.0) {
        double out[12], F[4], flags[2];
        rotor_outputs(r, out);
        contact(r, out, F, flags);
        for (int k = 0; k < 4; k++) u[k] += F[k];
    }
    u[4] = 1.0;
    memcpy(xa, r->x, sizeof r->x);
    xa[N] = cos(r->beta);
    xa[N + 1] = sin(r->beta);
    for (int i = 0; i < N; i++) {
        const double *phi = d->Phi + i * NA, *gam = d->Gam + i * 5;
        double s = 0.0;
        for (int j = 0; j < NA; j++) s += phi[j] * xa[j];
        for (int j = 0; j < 5; j++) s += gam[j] * u[j];
        nx[i] = s;
    }
    memcpy(r->x, nx, sizeof r->x);
    r->beta += r->omega * h;
    return 1;
}

int model_after_set(Instance *c, const amb_vr vr[], size_t n) {
    (void)c; (void)vr; (void)n;
    return 1;
}
