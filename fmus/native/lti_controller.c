/* A discrete LTI controller as a native FMI 2.0 co-simulation FMU (amb-cosim export-controller --native).
 *
 *   x[k+1] = A x[k] + B u[k],   y[k] = gain (C x[k] + D u[k])
 *
 * The same semantics as the pythonfmu slave (fmus/slaves/lti_controller.py): the outputs are
 * evaluated from the present state and inputs whenever they are read; each doStep spans a whole
 * number of samples DT (the inputs held over them), otherwise it fails with a logged error; at
 * the end of initialization the state is put at the equilibrium x = A x + B u0 of the constant
 * inputs u0 (the u0_* parameters; 0 = at rest); an integrator driven by a nonzero u0 has none and
 * initialization fails. The design (matrices, sample period, port layout) is the generated
 * header model.h; value references: inputs 0..NU-1, outputs NU..NU+NY-1, gain, then u0_*.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"

#define VR_GAIN (NU + NY)
#define VR_U0 (NU + NY + 1)
#define NVARS (NU + NY + 1 + NU)
#define NXA (NX > 0 ? NX : 1)

/* no libm: the binary needs nothing but the C library, also when rebuilt from sources/ */
static double absd(double a) { return a < 0 ? -a : a; }

typedef struct {
    double v[NVARS];        /* every variable by value reference */
    double x[NXA];          /* the state */
    int initialized;
    double time;
    fmi2CallbackFunctions cb;
    char name[256];
} Instance;

static void logmsg(Instance *c, fmi2Status status, const char *category, const char *msg) {
    if (c->cb.logger) c->cb.logger(c->cb.componentEnvironment, c->name, status, category, "%s", msg);
}

static void outputs(Instance *c) {
    for (int i = 0; i < NY; i++) {
        double s = 0.0;
        for (int j = 0; j < NX; j++) s += C_[i * NXA + j] * c->x[j];
        for (int j = 0; j < NU; j++) s += D_[i * NU + j] * c->v[j];
        c->v[NU + i] = c->v[VR_GAIN] * s;
    }
}

static void update(Instance *c) {
    double nx[NXA];
    for (int i = 0; i < NX; i++) {
        double s = 0.0;
        for (int j = 0; j < NX; j++) s += A_[i * NXA + j] * c->x[j];
        for (int j = 0; j < NU; j++) s += B_[i * NU + j] * c->v[j];
        nx[i] = s;
    }
    for (int i = 0; i < NX; i++) c->x[i] = nx[i];
}

/* x = A x + B u0 by Gaussian elimination with partial pivoting on (I - A) x = B u0 */
static int steady(Instance *c) {
    double M[NXA][NXA + 1];
    int any = 0;
    for (int j = 0; j < NU; j++) any |= c->v[VR_U0 + j] != 0.0;
    for (int i = 0; i < NX; i++) c->x[i] = 0.0;
    if (!any || NX == 0) return 1;
    for (int i = 0; i < NX; i++) {
        double b = 0.0;
        for (int j = 0; j < NX; j++) M[i][j] = (i == j ? 1.0 : 0.0) - A_[i * NXA + j];
        for (int j = 0; j < NU; j++) b += B_[i * NU + j] * c->v[VR_U0 + j];
        M[i][NX] = b;
    }
    for (int k = 0; k < NX; k++) {
        int p = k;
        for (int i = k + 1; i < NX; i++) if (absd(M[i][k]) > absd(M[p][k])) p = i;
        if (absd(M[p][k]) < 1e-13) return 0;
        if (p != k) for (int j = 0; j <= NX; j++) { double t = M[k][j]; M[k][j] = M[p][j]; M[p][j] = t; }
        for (int i = k + 1; i < NX; i++) {
            double f = M[i][k] / M[k][k];
            for (int j = k; j <= NX; j++) M[i][j] -= f * M[k][j];
        }
    }
    for (int i = NX - 1; i >= 0; i--) {
        double s = M[i][NX];
        for (int j = i + 1; j < NX; j++) s -= M[i][j] * c->x[j];
        c->x[i] = s / M[i][i];
    }
    return 1;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, MODEL_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "%s", "wrong FMU type or GUID (this FMU is co-simulation only)");
        return NULL;
    }
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->v[VR_GAIN] = GAIN_START;
    for (int j = 0; j < NU; j++) c->v[VR_U0 + j] = U0_START[j];
    return c;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stopDefined, fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Instance *)c)->time = start; return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!steady(s)) {
        logmsg(s, fmi2Error, "error", "the controller has no steady state for this input (integral action on a nonzero input)");
        return fmi2Error;
    }
    s->initialized = 1;
    outputs(s);
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = (Instance *)c;
    memset(s->v, 0, sizeof s->v);
    memset(s->x, 0, sizeof s->x);
    s->v[VR_GAIN] = GAIN_START;
    for (int j = 0; j < NU; j++) s->v[VR_U0 + j] = U0_START[j];
    s->initialized = 0;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    if (s->initialized) outputs(s);
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS) { logmsg(s, fmi2Error, "error", "unknown value reference"); return fmi2Error; }
        value[i] = s->v[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || (vr[i] >= NU && vr[i] < NU + NY)) {
            logmsg(s, fmi2Error, "error", "value reference is not an input or parameter"); return fmi2Error;
        }
        if (vr[i] >= VR_U0 && s->initialized) {
            logmsg(s, fmi2Error, "error", "u0_* are fixed parameters"); return fmi2Error;
        }
        s->v[vr[i]] = value[i];
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) {
    (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *s = (Instance *)c;
    (void)noSetPrior;
    long k = h > 0 ? (long)(h / DT + 0.5) : 0;
    if (k < 1 || absd(k * DT - h) > 1e-9 * (h > 1e-12 ? h : 1e-12) + 1e-15) {
        char msg[160];
        snprintf(msg, sizeof msg, "step %.17g s is not a multiple of the sample period Ts = %.17g s", h, DT);
        logmsg(s, fmi2Error, "error", msg);
        return fmi2Error;
    }
    for (long i = 0; i < k; i++) update(s);
    s->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

/* not supported: FMU state, derivatives, asynchronous status */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *st) { (void)c; (void)st; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate st, size_t *n) { (void)c; (void)st; (void)n; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate st, fmi2Byte b[], size_t n) { (void)c; (void)st; (void)b; (void)n; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *st) { (void)c; (void)b; (void)n; (void)st; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
                                        size_t nz, const fmi2Real dv[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error;
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                       const fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
                                        fmi2Real v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v) { (void)c; (void)s; (void)v; return fmi2Discard; }
