/* The FMI 2.0 co-simulation API of every native FMU of amb-cosim, on the model hooks of
 * amb_native.h and the variable table of the generated model.h (NVARS, VAR_KIND 'r'/'b'/'s',
 * VAR_CAUS 'i'nput/'o'utput/'p'arameter, VAR_START, STR_START, MODEL_GUID).
 *
 * Semantics shared with the pythonfmu twins: values may be set before initialization (starts
 * and parameters) and after it (inputs, tunable parameters: the model's after_set hook decides);
 * outputs are evaluated from the present state and inputs when they are read; a failing step
 * or initialization returns fmi2Error with its reason in the log. No FMU state, no derivatives.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "amb_native.h"
#include "model.h"

/* The message goes to the logger as its format string, with any % doubled: hosts that do not
 * expand the logger's variable arguments (fmpy's ctypes callback) show it all the same. */
void amb_log(Instance *c, fmi2Status status, const char *fmt, ...) {
    char msg[1024], esc[2048];
    size_t k = 0;
    va_list ap;
    if (!c->cb.logger) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    for (const char *p = msg; *p && k + 2 < sizeof esc; p++) {
        if (*p == '%') esc[k++] = '%';
        esc[k++] = *p;
    }
    esc[k] = 0;
    c->cb.logger(c->cb.componentEnvironment, c->name, status, status == fmi2OK ? "info" : "error", esc);
}

const char *amb_repr(double x, char buf[32]) {
    int d = 1, e;
    if (!isfinite(x)) { snprintf(buf, 32, "%s", x != x ? "nan" : (x > 0 ? "inf" : "-inf")); return buf; }
    for (; d < 17; d++) {                                    /* the fewest digits that read back as x */
        snprintf(buf, 32, "%.*e", d - 1, x);
        if (strtod(buf, NULL) == x) break;
    }
    snprintf(buf, 32, "%.*e", d - 1, x);
    e = atoi(strchr(buf, 'e') + 1);
    if (e >= -4 && e < 16) {                                 /* Python's repr: fixed notation here */
        snprintf(buf, 32, "%.*f", d - 1 - e > 0 ? d - 1 - e : 0, x);
        if (!strchr(buf, '.')) strncat(buf, ".0", 31 - strlen(buf));
    }
    return buf;
}

long amb_samples(Instance *c, double h, double Ts) {
    char b1[32], b2[32];
    double q = h / Ts, d;
    long k = (long)(q + 0.5);
    d = k * Ts - h;
    if (d < 0) d = -d;
    if (!(Ts > 0) || !(h > 0) || k < 1 || d > 1e-9 * (h > 1e-12 ? h : 1e-12) + 1e-15) {
        amb_log(c, fmi2Error, "step %s s is not a multiple of the sample period Ts = %s s", amb_repr(h, b1),
                amb_repr(Ts, b2));
        return 0;
    }
    return k;
}

static void set_starts(Instance *c) {
    for (int i = 0; i < NVARS; i++) {
        c->v[i] = VAR_START[i];
        free(c->s[i]);
        c->s[i] = NULL;
        if (VAR_KIND[i] == 's') {
            const char *s = STR_START[i] ? STR_START[i] : "";
            c->s[i] = (char *)malloc(strlen(s) + 1);
            if (c->s[i]) strcpy(c->s[i], s);
        }
    }
}

static int check_vr(Instance *c, const fmi2ValueReference vr[], size_t n, char kind, int setting) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || VAR_KIND[vr[i]] != kind) {
            amb_log(c, fmi2Error, "value reference %u is not a variable of this type", (unsigned)vr[i]);
            return 0;
        }
        if (setting && VAR_CAUS[vr[i]] != 'i' && VAR_CAUS[vr[i]] != 'p') {
            amb_log(c, fmi2Error, "value reference %u is not an input or parameter", (unsigned)vr[i]);
            return 0;
        }
    }
    return 1;
}

static fmi2Status refresh(Instance *c) {
    if (c->initialized && c->dirty) {
        if (!model_outputs(c)) return fmi2Error;
        c->dirty = 0;
    }
    return fmi2OK;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (!s) return;
    free(s->state);
    if (s->s) for (int i = 0; i < NVARS; i++) free(s->s[i]);
    free(s->s);
    free(s->v);
    free(s);
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging) {
    (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, MODEL_GUID) != 0) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "error",
                              "wrong FMU type or GUID (this FMU is co-simulation only)");
        return NULL;
    }
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    if (functions) c->cb = *functions;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->v = (double *)calloc(NVARS, sizeof(double));
    c->s = (char **)calloc(NVARS, sizeof(char *));
    c->state = calloc(1, model_state_size);
    if (!c->v || !c->s || !c->state) {
        amb_log(c, fmi2Error, "out of memory");
        fmi2FreeInstance(c);
        return NULL;
    }
    set_starts(c);
    c->dirty = 1;
    return c;
}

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
    if (!model_init(s)) return fmi2Error;
    s->initialized = 1;
    s->dirty = 1;
    return refresh(s);
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = (Instance *)c;
    memset(s->state, 0, model_state_size);
    set_starts(s);
    s->initialized = 0;
    s->dirty = 1;
    return fmi2OK;
}

static fmi2Status get_values(Instance *s, const fmi2ValueReference vr[], size_t n, double out[], char kind) {
    if (!check_vr(s, vr, n, kind, 0) || refresh(s) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) out[i] = s->v[vr[i]];
    return fmi2OK;
}

static fmi2Status set_values(Instance *s, const fmi2ValueReference vr[], size_t n, const double in[], char kind) {
    if (!check_vr(s, vr, n, kind, 1)) return fmi2Error;
    for (size_t i = 0; i < n; i++) s->v[vr[i]] = in[i];
    s->dirty = 1;
    if (s->initialized && !model_after_set(s, vr, n)) return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    return get_values((Instance *)c, vr, n, value, 'r');
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    return set_values((Instance *)c, vr, n, value, 'r');
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    if (!check_vr(s, vr, n, 'b', 0) || refresh(s) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = s->v[vr[i]] != 0.0;
    return fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    if (!check_vr(s, vr, n, 'b', 1)) return fmi2Error;
    for (size_t i = 0; i < n; i++) s->v[vr[i]] = value[i] ? 1.0 : 0.0;
    s->dirty = 1;
    if (s->initialized && !model_after_set(s, vr, n)) return fmi2Error;
    return fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    Instance *s = (Instance *)c;
    if (!check_vr(s, vr, n, 's', 0)) return fmi2Error;
    for (size_t i = 0; i < n; i++) value[i] = s->s[vr[i]] ? s->s[vr[i]] : "";
    return fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    Instance *s = (Instance *)c;
    if (!check_vr(s, vr, n, 's', 1)) return fmi2Error;
    if (s->initialized) { amb_log(s, fmi2Error, "String parameters are fixed after initialization"); return fmi2Error; }
    for (size_t i = 0; i < n; i++) {
        const char *v = value[i] ? value[i] : "";
        char *copy = (char *)malloc(strlen(v) + 1);
        if (!copy) { amb_log(s, fmi2Error, "out of memory"); return fmi2Error; }
        strcpy(copy, v);
        free(s->s[vr[i]]);
        s->s[vr[i]] = copy;
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    (void)vr; (void)v;
    if (n) amb_log((Instance *)c, fmi2Error, "this FMU has no Integer variables");
    return n ? fmi2Error : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    return fmi2GetInteger(c, vr, n, (fmi2Integer *)v);
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    Instance *s = (Instance *)c;
    (void)noSetPrior;
    if (!s->initialized) { amb_log(s, fmi2Error, "doStep before initialization"); return fmi2Error; }
    if (!model_step(s, t, h)) return fmi2Error;
    s->time = t + h;
    s->dirty = 1;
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
