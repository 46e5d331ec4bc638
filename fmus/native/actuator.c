/* Native twin of the actuator FMU (fmus/slaves/actuator.py over components/actuator.py): power
 * amplifiers with current P-loop and UP/DOWN electromagnets, four axes 1x, 2x, 1y, 2y.
 *
 * linear (Eq 2-3): L_dyn0 di_c/dt = k_cf (i_ref - i_c), F = c0 p + h_f0 K_act i_c, integrated exactly
 * (K_act = X diag(force_factor), X the x-y coupling; with the eddy-current lag the lagged current).
 * nonlinear: per coil the amplifier reference clip(i_bias +/- i_ref, 0, i_max), voltage
 * clip(k_cf (ref - i), +/-V_max), L di/dt = V - r i - e with the motion voltage e = dF/di dp/dt;
 * each coil integrated in closed form (linear and voltage-saturated regimes, the instant of
 * leaving saturation solved for), the inductance at an estimate of the step's mid-current when it
 * falls with the current (variable_inductance); force of one magnet k_m x_e^2, x = i/(s0 -/+ p),
 * x_e = x / (1 + (x/x_s)^n)^(1/n); the optional eddy-current lag of the force-producing current
 * and x-y force coupling. Coil arrays: UP 1x, 2x, 1y, 2y, then DOWN 1x, 2x, 1y, 2y.
 *
 * model.h holds the two constants that are not FMU parameters: SATURATION_ORDER, I_FMAX.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

typedef struct {
    double i_bias, i_max, V_max, k_cf, L, r, h_f0, c0, h_f00, c00, F_static, eddy_lag_deg, eddy_lag_frequency,
           xy_coupling, ff[4], air_gap, stator_k, stator_c;
    int linear, variable;
    double s0, k_m, x_s;
    double i_c[4], i_f[4];              /* linear model state, its force-producing (lagged) current [A] */
    double i_coil[8], V_coil[8], L_step[8], i_force[8];
    double sat[4], stator[2];           /* flags: voltage/current limit per axis, stator contact per end */
    int cached;                         /* dF/di of the coil currents at cache_pos, from the last outputs */
    double cache_pos[4], cache_dfdi[8];
} Actuator;

const size_t model_state_size = sizeof(Actuator);

/* the parameters from the values; 0 (logged) for constants no actuator can have (actuator.check) */
static int params(Instance *c, Actuator *a) {
    const double *v = c->v;
    char b1[32], b2[32];
    a->i_bias = v[VR_i_bias]; a->i_max = v[VR_i_max]; a->V_max = v[VR_V_max]; a->k_cf = v[VR_k_cf];
    a->L = v[VR_L_dyn]; a->r = v[VR_r]; a->h_f0 = v[VR_h_f0]; a->c0 = v[VR_c0]; a->h_f00 = v[VR_h_f00];
    a->c00 = v[VR_c00]; a->F_static = v[VR_F_static]; a->eddy_lag_deg = v[VR_eddy_lag_deg];
    a->eddy_lag_frequency = v[VR_eddy_lag_frequency]; a->xy_coupling = v[VR_xy_coupling];
    a->air_gap = v[VR_air_gap]; a->stator_k = v[VR_stator_stiffness]; a->stator_c = v[VR_stator_damping];
    const char *pos_names[] = {"i_max", "V_max", "k_cf", "L_dyn", "h_f0", "h_f00", "c00", "F_static", "saturation_order"};
    const double pos[] = {a->i_max, a->V_max, a->k_cf, a->L, a->h_f0, a->h_f00, a->c00, a->F_static, SATURATION_ORDER};
    for (int k = 0; k < 9; k++)
        if (!(isfinite(pos[k]) && pos[k] > 0)) {
            amb_log(c, AMB_ERROR, "%s: actuator: %s must be a positive finite number, got %s", c->name, pos_names[k], amb_repr(pos[k], b1));
            return 0;
        }
    const char *nn_names[] = {"r", "c0", "eddy_lag_deg", "xy_coupling", "air_gap", "stator_stiffness", "stator_damping"};
    const double nn[] = {a->r, a->c0, a->eddy_lag_deg, fabs(a->xy_coupling), a->air_gap, a->stator_k, a->stator_c};
    for (int k = 0; k < 7; k++)
        if (!(isfinite(nn[k]) && nn[k] >= 0)) {
            amb_log(c, AMB_ERROR, "%s: actuator: %s must be a finite number >= 0, got %s", c->name, nn_names[k], amb_repr(nn[k], b1));
            return 0;
        }
    for (int k = 0; k < 4; k++) {
        a->ff[k] = v[VR_force_factor_1x + k];
        if (!(isfinite(a->ff[k]) && a->ff[k] > 0)) {
            amb_log(c, AMB_ERROR, "%s: actuator: force_factor must be four positive finite numbers, got %s", c->name,
                    amb_repr(a->ff[k], b1));
            return 0;
        }
    }
    if (!(a->eddy_lag_deg < 90.0)) {
        amb_log(c, AMB_ERROR, "%s: actuator: eddy_lag_deg must be below 90 deg (a first-order lag), got %s", c->name,
                amb_repr(a->eddy_lag_deg, b1));
        return 0;
    }
    if (!(0 < a->i_bias && a->i_bias < a->i_max)) {
        amb_log(c, AMB_ERROR, "%s: actuator: i_bias must lie in (0, i_max = %s), got %s", c->name, amb_repr(a->i_max, b1),
                amb_repr(a->i_bias, b2));
        return 0;
    }
    if (a->eddy_lag_deg != 0.0 && !(a->eddy_lag_frequency > 0.0)) {
        amb_log(c, AMB_ERROR, "%s: actuator: eddy_lag_deg is set but eddy_lag_frequency is not (a positive frequency [Hz])", c->name);
        return 0;
    }
    return 1;
}

/* y^n and y^(1/n) for the saturation order n: for a whole power of two up to 64 (the shipped 8) by
 * squaring and square roots, within a few ulps of pow and several times faster (the force law is
 * evaluated for every coil at every step); else pow. The loops fold at compile time. */
#define ORDER_BY_SQUARING (SATURATION_ORDER == 2.0 || SATURATION_ORDER == 4.0 || SATURATION_ORDER == 8.0 || \
                           SATURATION_ORDER == 16.0 || SATURATION_ORDER == 32.0 || SATURATION_ORDER == 64.0)

static double pow_order(double y) {
    if (!ORDER_BY_SQUARING) return pow(y, SATURATION_ORDER);
    for (double m = SATURATION_ORDER; m > 1.0; m /= 2.0) y *= y;
    return y;
}

static double root_order(double y) {
    if (!ORDER_BY_SQUARING) return pow(y, 1.0 / SATURATION_ORDER);
    for (double m = SATURATION_ORDER; m > 1.0; m /= 2.0) y = sqrt(y);
    return y;
}

/* s0, k_m, x_s of the force law (actuator.nonlinear_constants) */
static int constants(Instance *c, Actuator *a) {
    char b1[32];
    a->s0 = a->h_f00 * a->i_bias / a->c00;
    a->k_m = a->h_f00 * a->s0 * a->s0 / (4.0 * a->i_bias);
    double x = a->i_max / a->s0, xe = sqrt(a->F_static / a->k_m), n = SATURATION_ORDER;
    if (xe >= x) {
        amb_log(c, AMB_ERROR, "%s: F_static %s N needs no saturation (unsaturated force %.0f N)", c->name, amb_repr(a->F_static, b1),
                a->k_m * x * x);
        return 0;
    }
    a->x_s = x / pow(pow(x / xe, n) - 1.0, 1.0 / n);
    return 1;
}

/* force of one magnet [N] and dF/di [N/A] at current i [A] and gap [m]; at a closed gap the limit
 * gap -> 0+ (the flux saturated: F = k_m x_s^2, dF/di = 0) */
static int coil_force(Instance *c, const Actuator *a, double i, double gap, double *F, double *dFdi) {
    (void)c;
    if (gap <= 0.0) {
        *F = i > 0.0 ? a->k_m * a->x_s * a->x_s : 0.0;
        *dFdi = 0.0;
        return 1;
    }
    double x = i / gap, rx = pow_order(x / a->x_s), den = root_order(1.0 + rx), xe = x / den;
    *F = a->k_m * xe * xe;
    *dFdi = 2.0 * a->k_m * xe / (den * (1.0 + rx) * gap);
    return 1;
}

static double inductance(const Actuator *a, double i) {
    if (!a->variable) return a->L;
    double r = pow_order((i > 0.0 ? i : 0.0) / a->s0 / a->x_s);
    return a->L / (root_order(1.0 + r) * (1.0 + r));
}

/* force per axis and dF/di per coil for coil currents cur (8) and displacements pos (4) */
static int forces(Instance *c, const Actuator *a, const double cur[8], const double pos[4], double F[4], double dfdi[8]) {
    for (int k = 0; k < 4; k++) {
        double fu, fd;
        if (!coil_force(c, a, cur[k], a->s0 - pos[k], &fu, &dfdi[k])) return 0;
        if (!coil_force(c, a, cur[4 + k], a->s0 + pos[k], &fd, &dfdi[4 + k])) return 0;
        F[k] = (fu - fd) * a->ff[k];                    /* k_m per axis: both magnets of the axis */
        dfdi[k] *= a->ff[k];
        dfdi[4 + k] *= a->ff[k];
    }
    return 1;
}

static void couple(const Actuator *a, const double F[4], double out[4]) {
    double k = a->xy_coupling;
    out[0] = F[0] + k * F[2]; out[1] = F[1] + k * F[3]; out[2] = F[2] + k * F[0]; out[3] = F[3] + k * F[1];
    if (k == 0.0) memcpy(out, F, sizeof(double) * 4);
}

static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static void coil_reference(const Actuator *a, const double i_ref[4], double ref[8]) {
    for (int k = 0; k < 4; k++) {
        ref[k] = clip(a->i_bias + i_ref[k], 0.0, a->i_max);
        ref[4 + k] = clip(a->i_bias - i_ref[k], 0.0, a->i_max);
    }
}

int model_init(Instance *c) {
    Actuator *a = (Actuator *)c->state;
    if (!params(c, a) || !constants(c, a)) return 0;
    a->linear = c->v[VR_linear] != 0.0;
    a->variable = c->v[VR_variable_inductance] != 0.0;
    double i_ref[4], ref[8];
    for (int k = 0; k < 4; k++) i_ref[k] = a->i_c[k] = a->i_f[k] = c->v[VR_i_ref0_1x + k];
    coil_reference(a, i_ref, ref);
    for (int j = 0; j < 8; j++) {
        a->i_coil[j] = clip(a->k_cf * ref[j] / (a->k_cf + a->r), 0.0, a->i_max);
        a->L_step[j] = inductance(a, a->i_coil[j]);
        a->i_force[j] = a->i_coil[j];
        a->V_coil[j] = a->k_cf * (ref[j] - a->i_coil[j]);
    }
    for (int k = 0; k < 4; k++) a->sat[k] = 0.0;
    a->stator[0] = a->stator[1] = 0.0;
    a->cached = 0;
    return 1;
}

/* the stator poles as a radial stop per end at the air gap (Actuator.stator_contact): adds the
 * contact force to F, sets the flags */
static void stator_contact(Actuator *a, const double pos[4], const double vel[4], double F[4]) {
    a->stator[0] = a->stator[1] = 0.0;
    if (!(a->air_gap > 0.0)) return;
    for (int e = 0; e < 2; e++) {
        double x = pos[e], y = pos[e + 2], r = hypot(x, y);
        if (r < a->air_gap) continue;
        a->stator[e] = 1.0;
        if (a->stator_k > 0.0) {
            double vr = (x * vel[e] + y * vel[e + 2]) / r;
            double fn = a->stator_k * (r - a->air_gap) + a->stator_c * (vr > 0.0 ? vr : 0.0);
            F[e] = F[e] + -fn * x / r;
            F[e + 2] = F[e + 2] + -fn * y / r;
        }
    }
}

int model_outputs(Instance *c) {
    Actuator *a = (Actuator *)c->state;
    double *v = c->v, F[4];
    const double *pos = v + VR_p_1x;
    if (a->linear) {
        const double *i = a->eddy_lag_deg != 0.0 ? a->i_f : a->i_c;
        double g[4], gc[4];
        for (int k = 0; k < 4; k++) g[k] = i[k] * a->ff[k];
        couple(a, g, gc);                                   /* F = c0 p + h_f0 K_act i */
        for (int k = 0; k < 4; k++) {
            F[k] = a->c0 * pos[k] + a->h_f0 * gc[k];
            v[VR_i_up_1x + k] = a->i_bias + a->i_c[k];
            v[VR_i_dn_1x + k] = a->i_bias - a->i_c[k];
        }
    } else {
        double Fa[4], dfdi[8];
        if (!forces(c, a, a->eddy_lag_deg != 0.0 ? a->i_force : a->i_coil, pos, Fa, dfdi)) return 0;
        couple(a, Fa, F);
        if (a->eddy_lag_deg == 0.0) {   /* dF/di of the coil currents: the next step needs it (as the twin) */
            memcpy(a->cache_pos, pos, sizeof a->cache_pos);
            memcpy(a->cache_dfdi, dfdi, sizeof a->cache_dfdi);
            a->cached = 1;
        }
        for (int k = 0; k < 4; k++) {
            v[VR_i_up_1x + k] = a->i_coil[k];
            v[VR_i_dn_1x + k] = a->i_coil[4 + k];
        }
    }
    stator_contact(a, pos, v + VR_v_1x, F);
    v[VR_stator_contact_1] = a->stator[0];
    v[VR_stator_contact_2] = a->stator[1];
    for (int k = 0; k < 4; k++) {
        v[VR_F_1x + k] = F[k];
        v[VR_V_up_1x + k] = a->V_coil[k];
        v[VR_V_dn_1x + k] = a->V_coil[4 + k];
        v[VR_sat_1x + k] = a->sat[k];
    }
    return 1;
}

/* closed-form coil update over h with inductance L: current, voltage, 1 if a limit was hit */
static int advance(const Actuator *a, double h, double i0, double rc, double e, double L, double *i_out, double *V_out) {
    double k_cf = a->k_cf, r = a->r, Vm = a->V_max;
    double V0 = k_cf * (rc - i0), i_mid = i0, t_sat = 0.0;
    int sat = fabs(V0) > Vm;
    if (sat) {
        /* saturated: L di/dt = Vs - e - r i  ->  i_inf + (i0 - i_inf) exp(-r t/L) */
        double Vs = V0 > 0.0 ? Vm : -Vm, i_inf = (Vs - e) / r;
        double ratio = (rc - Vs / k_cf - i_inf) / (i0 - i_inf);      /* where |k_cf (ref - i)| = V_max */
        t_sat = (0.0 < ratio && ratio < 1.0) ? fmin(-(L / r) * log(ratio), h) : h;
        i_mid = i_inf + (i0 - i_inf) * exp(-t_sat * r / L);
    }
    /* linear regime: L di/dt = k_cf ref - e - (k_cf + r) i  ->  exact exponential */
    double i_ss = (k_cf * rc - e) / (k_cf + r);
    double i1 = i_ss + (i_mid - i_ss) * exp(-(h - t_sat) * (k_cf + r) / L);
    if (i1 <= 0.0) { i1 = 0.0; sat = 1; }
    else if (i1 >= a->i_max) { i1 = a->i_max; sat = 1; }
    double V1 = k_cf * (rc - i1);
    if (V1 >= Vm || V1 <= -Vm) { V1 = V1 > 0.0 ? Vm : -Vm; sat = 1; }
    *i_out = i1;
    *V_out = V1;
    return sat;
}

int model_step(Instance *c, double t, double h) {
    Actuator *a = (Actuator *)c->state;
    const double *v = c->v, *i_ref = v + VR_i_ref_1x, *pos = v + VR_p_1x, *vel = v + VR_v_1x;
    (void)t;
    if (a->linear) {
        double ex = exp(-h * a->k_cf / a->L), ea = 0.0, eb = 0.0;
        if (a->eddy_lag_deg != 0.0) {       /* the lag as in the nonlinear model below */
            double tau = tan(a->eddy_lag_deg * (AMB_PI / 180.0)) / (2 * AMB_PI * a->eddy_lag_frequency);
            ea = exp(-h / tau);
            eb = tau / h * (1.0 - ea);
        }
        for (int k = 0; k < 4; k++) {
            double i_c0 = a->i_c[k];
            a->i_c[k] = i_ref[k] + (i_c0 - i_ref[k]) * ex;
            if (a->eddy_lag_deg != 0.0) a->i_f[k] = a->i_c[k] + (a->i_f[k] - i_c0) * ea + (i_c0 - a->i_c[k]) * eb;
            double dv = a->k_cf * (i_ref[k] - a->i_c[k]);
            a->V_coil[k] = dv;
            a->V_coil[4 + k] = -dv;
        }
        return 1;
    }
    double ref[8], Fa[4], dfdi[8], i_new[8], V_new[8];
    int hit[8];
    coil_reference(a, i_ref, ref);
    if (a->cached && !memcmp(a->cache_pos, pos, sizeof a->cache_pos))
        memcpy(dfdi, a->cache_dfdi, sizeof dfdi);
    else if (!forces(c, a, a->i_coil, pos, Fa, dfdi))
        return 0;
    a->cached = 0;                      /* the currents change */
    double k_cf = a->k_cf, r = a->r, Vm = a->V_max;
    for (int j = 0; j < 8; j++) {
        int k = j & 3;
        double i0 = a->i_coil[j], rc = ref[j];
        double e = dfdi[j] * (j < 4 ? vel[k] : -vel[k]);          /* motion voltage [V] */
        double L = a->L;
        if (a->variable) {
            /* inductance at an estimate of the step's mid-current: half an explicit step, not
             * beyond the current the coil is heading for */
            double V0 = clip(k_cf * (rc - i0), -Vm, Vm);
            double i_half = i0 + 0.5 * h * (V0 - r * i0 - e) / a->L_step[j];
            double i_ss = (k_cf * rc - e) / (k_cf + r);
            i_half = i_half > i0 ? fmin(i_half, fmax(i0, i_ss)) : fmax(i_half, fmin(i0, i_ss));
            a->L_step[j] = L = inductance(a, i_half);
        }
        hit[j] = advance(a, h, i0, rc, e, L, &i_new[j], &V_new[j]);
    }
    if (a->eddy_lag_deg != 0.0) {
        /* first-order lag of the force-producing current, driven by the coil current
         * interpolated linearly over the step (exact for that input) */
        double tau = tan(a->eddy_lag_deg * (AMB_PI / 180.0)) / (2 * AMB_PI * a->eddy_lag_frequency);
        double ea = exp(-h / tau), eb = tau / h * (1.0 - ea);
        for (int j = 0; j < 8; j++)
            a->i_force[j] = i_new[j] + (a->i_force[j] - a->i_coil[j]) * ea + (a->i_coil[j] - i_new[j]) * eb;
    }
    memcpy(a->i_coil, i_new, sizeof i_new);
    memcpy(a->V_coil, V_new, sizeof V_new);
    for (int k = 0; k < 4; k++) a->sat[k] = (hit[k] || hit[k + 4]) ? 1.0 : 0.0;
    return 1;
}

/* i_max, V_max and k_cf are tunable: a set of any of them takes every parameter's present value */
int model_after_set(Instance *c, const amb_vr vr[], size_t n) {
    Actuator *a = (Actuator *)c->state;
    int tunable = 0;
    for (size_t i = 0; i < n; i++) tunable |= vr[i] == VR_i_max || vr[i] == VR_V_max || vr[i] == VR_k_cf;
    if (!tunable) return 1;
    Actuator p = *a;
    if (!params(c, &p)) return 0;
    *a = p;
    a->cached = 0;
    return 1;
}
