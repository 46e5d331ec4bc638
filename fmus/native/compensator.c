/* Native twin of the unbalance-compensator FMU (fmus/slaves/compensator.py over
 * components/compensator.py, Lantto 1999 Sec 4.2-4.3, Eq 37-43), channels 1x, 2x, 1y, 2y.
 *
 * Every sample (period Ts) at phase gamma: yc = y + Re(u_S e^{j gamma}) [m]; y_S = 2 G_L(yc e^{-j gamma})
 * with the second-order low-pass G_L of Eq 38 discretized by zero-order hold; every `interval`
 * while |speed| >= start_speed, enabled and not frozen: u_S <- u_S - k_unb(speed) y_S with k_unb
 * scheduled by speed band. The speed [Hz] is measured from the rate of beta between doSteps and
 * the phase advances at it within a step. The enable/freeze/reset inputs act when set (reset on a
 * rising edge), as in the twin.
 *
 * model.h: F_FILTER [Hz], ZETA_FILTER, INTERVAL [s], NBANDS, BAND_FROM [Hz], BAND_ABS, BAND_DEG [deg]
 * (sorted by BAND_FROM).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

typedef struct {
    double Ts, start_speed;
    double Ad[4], Bd[2], Cd[2], Dd;
    double xf[2][8];                    /* filter states for Re and Im of the 4 channels */
    long n_update, k, updates;
    double yS_re[4], yS_im[4], uS_re[4], uS_im[4];
    double speed, beta_prev;
    int have_beta, enabled, frozen;
    double reset_prev;
} Compensator;

const size_t model_state_size = sizeof(Compensator);

int model_init(Instance *c) {
    Compensator *p = (Compensator *)c->state;
    char b1[32];
    p->Ts = c->v[VR_Ts];
    p->start_speed = c->v[VR_start_speed];
    if (!(p->Ts > 0)) {
        amb_log(c, AMB_ERROR, "%s: sample period Ts must be positive, got %s", c->name, amb_repr(p->Ts, b1));
        return 0;
    }
    /* G_L = w^2 / (s^2 + 2 zeta w s + w^2): x' = [[0, 1], [-w^2, -2 zeta w]] x + [0, w^2] u, y = x1 */
    double w = 2 * AMB_PI * F_FILTER, Z[9] = {0}, E[9];
    Z[1] = p->Ts;
    Z[3] = -w * w * p->Ts;
    Z[4] = -2 * ZETA_FILTER * w * p->Ts;
    Z[5] = w * w * p->Ts;
    if (!la_expm(3, Z, E)) { amb_log(c, AMB_ERROR, "out of memory"); return 0; }
    p->Ad[0] = E[0]; p->Ad[1] = E[1]; p->Ad[2] = E[3]; p->Ad[3] = E[4];
    p->Bd[0] = E[2]; p->Bd[1] = E[5];
    p->Cd[0] = 1.0; p->Cd[1] = 0.0; p->Dd = 0.0;
    long nu = (long)nearbyint(INTERVAL / p->Ts);
    p->n_update = nu > 1 ? nu : 1;
    p->enabled = 1;
    return 1;
}

static double k_unb(double speed, double *im) {
    double re = 0.0;
    *im = 0.0;
    for (int b = 0; b < NBANDS; b++)
        if (fabs(speed) >= BAND_FROM[b]) {
            re = BAND_ABS[b] * cos(BAND_DEG[b] * (AMB_PI / 180.0));
            *im = BAND_ABS[b] * sin(BAND_DEG[b] * (AMB_PI / 180.0));
        }
    return re;
}

static void compensated(const Compensator *p, const double y[4], double gamma, double yc[4]) {
    double cg = cos(gamma), sg = sin(gamma);
    for (int k = 0; k < 4; k++) yc[k] = y[k] + (p->uS_re[k] * cg - p->uS_im[k] * sg);
}

static void update(Compensator *p, const double y[4], double gamma, double speed) {
    double yc[4], z[8], yf[8];
    compensated(p, y, gamma, yc);
    double cg = cos(gamma), sg = sin(gamma);
    for (int k = 0; k < 4; k++) { z[k] = yc[k] * cg; z[4 + k] = -yc[k] * sg; }
    for (int j = 0; j < 8; j++) {
        double x0 = p->xf[0][j], x1 = p->xf[1][j];
        yf[j] = p->Cd[0] * x0 + p->Cd[1] * x1 + p->Dd * z[j];
        p->xf[0][j] = p->Ad[0] * x0 + p->Ad[1] * x1 + p->Bd[0] * z[j];
        p->xf[1][j] = p->Ad[2] * x0 + p->Ad[3] * x1 + p->Bd[1] * z[j];
    }
    for (int k = 0; k < 4; k++) { p->yS_re[k] = 2.0 * yf[k]; p->yS_im[k] = 2.0 * yf[4 + k]; }
    p->k++;
    if (p->k % p->n_update == 0 && p->enabled && !p->frozen && fabs(speed) >= p->start_speed) {
        double ki, kr = k_unb(speed, &ki);
        for (int k = 0; k < 4; k++) {
            double re = kr * p->yS_re[k] - ki * p->yS_im[k], im = kr * p->yS_im[k] + ki * p->yS_re[k];
            p->uS_re[k] -= re;
            p->uS_im[k] -= im;
        }
        p->updates++;
    }
}

int model_outputs(Instance *c) {
    Compensator *p = (Compensator *)c->state;
    double *v = c->v, yc[4];
    compensated(p, v + VR_y_1x, v[VR_beta], yc);
    for (int k = 0; k < 4; k++) {
        v[VR_yc_1x + k] = yc[k];
        v[VR_yS_re_1x + k] = p->yS_re[k];
        v[VR_yS_im_1x + k] = p->yS_im[k];
        v[VR_uS_re_1x + k] = p->uS_re[k];
        v[VR_uS_im_1x + k] = p->uS_im[k];
    }
    v[VR_speed] = p->speed;
    v[VR_updates] = (double)p->updates;
    return 1;
}

int model_step(Instance *c, double t, double h) {
    Compensator *p = (Compensator *)c->state;
    double y[4], beta = c->v[VR_beta];
    (void)t;
    long n = amb_samples(c, h, p->Ts);
    if (!n) return 0;
    memcpy(y, c->v + VR_y_1x, sizeof y);
    if (p->have_beta) p->speed = (beta - p->beta_prev) / h / (2 * AMB_PI);
    p->beta_prev = beta;
    p->have_beta = 1;
    double w = 2 * AMB_PI * p->speed;
    for (long k = 0; k < n; k++) update(p, y, beta + w * k * p->Ts, p->speed);
    return 1;
}

int model_after_set(Instance *c, const amb_vr vr[], size_t n) {
    Compensator *p = (Compensator *)c->state;
    const double *v = c->v;
    p->enabled = v[VR_enable] >= 0.5;
    p->frozen = v[VR_freeze] >= 0.5;
    if (v[VR_reset] >= 0.5 && p->reset_prev < 0.5) {
        memset(p->uS_re, 0, sizeof p->uS_re);
        memset(p->uS_im, 0, sizeof p->uS_im);
    }
    p->reset_prev = v[VR_reset];
    for (size_t i = 0; i < n; i++) if (vr[i] == VR_start_speed) p->start_speed = v[VR_start_speed];
    return 1;
}
