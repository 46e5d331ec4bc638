/* The FMI 3.0 co-simulation API of a native FMU of amb-cosim, on the frame of amb_frame.h: the
 * same model, values and semantics as the FMI 2.0 shell, with FMI 3.0's types (Float64, Boolean,
 * String variables; `time` as the independent variable). Co-simulation only, without event mode,
 * early return, clocks or intermediate updates; no FMU state, no derivatives. */
#include <stdio.h>

#include "amb_frame.h"
#include "fmi3Functions.h"

#define OK(x) ((x) ? fmi3OK : fmi3Error)

typedef char vr_types_agree[sizeof(fmi3ValueReference) == sizeof(amb_vr) ? 1 : -1];

static void emit(Instance *c, int status, const char *msg) {
    fmi3LogMessageCallback log = (fmi3LogMessageCallback)c->logger;
    if (log) log(c->environment, (fmi3Status)status, status == AMB_OK ? "logAll" : "logStatusError", msg);
}

static int scalars(Instance *c, size_t nvr, size_t nvalues) {
    if (nvr == nvalues) return 1;
    amb_log(c, AMB_ERROR, "%u values for %u value references (this FMU has scalar variables only)", (unsigned)nvalues,
            (unsigned)nvr);
    return 0;
}

static fmi3Instance refuse(fmi3String name, fmi3InstanceEnvironment env, fmi3LogMessageCallback log, const char *why) {
    (void)name;
    if (log) log(env, fmi3Error, "logStatusError", why);
    return NULL;
}

static fmi3Status unsupported(fmi3Instance c, const char *what) {
    amb_log((Instance *)c, AMB_ERROR, "%s is not supported by this FMU", what);
    return fmi3Error;
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                         fmi3Boolean logging, fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference required[], size_t nRequired,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback intermediate) {
    (void)resources; (void)visible; (void)logging; (void)earlyReturnAllowed; (void)required; (void)intermediate;
    if (!frame_token_is_ours(token)) return refuse(name, env, log, "wrong instantiation token");
    if (eventModeUsed) return refuse(name, env, log, "this FMU has no event mode (hasEventMode is false)");
    if (nRequired) return refuse(name, env, log, "this FMU provides no intermediate variables");
    return frame_new(name, emit, (void (*)(void))log, env);
}
fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
                                          fmi3Boolean logging, fmi3InstanceEnvironment env, fmi3LogMessageCallback log) {
    (void)token; (void)resources; (void)visible; (void)logging;
    return refuse(name, env, log, "this FMU is co-simulation only");
}
fmi3Instance fmi3InstantiateScheduledExecution(fmi3String name, fmi3String token, fmi3String resources,
                                               fmi3Boolean visible, fmi3Boolean logging, fmi3InstanceEnvironment env,
                                               fmi3LogMessageCallback log, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lock, fmi3UnlockPreemptionCallback unlock) {
    (void)token; (void)resources; (void)visible; (void)logging; (void)clockUpdate; (void)lock; (void)unlock;
    return refuse(name, env, log, "this FMU is co-simulation only");
}
void fmi3FreeInstance(fmi3Instance c) { frame_free((Instance *)c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolDefined, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stopDefined, fmi3Float64 stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Instance *)c)->time = start; return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { return OK(frame_init((Instance *)c)); }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { frame_reset((Instance *)c); return fmi3OK; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Instance *s = (Instance *)c;
    if (!scalars(s, n, nv) || !frame_readable(s, vr, n, 'r')) return fmi3Error;
    for (size_t i = 0; i < n; i++) v[i] = frame_value(s, vr[i]);
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[], size_t nv) {
    Instance *s = (Instance *)c;
    if (!scalars(s, n, nv) || !frame_writable(s, vr, n, 'r')) return fmi3Error;
    for (size_t i = 0; i < n; i++) s->v[vr[i]] = v[i];
    return OK(frame_changed(s, vr, n));
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    Instance *s = (Instance *)c;
    if (!scalars(s, n, nv) || !frame_readable(s, vr, n, 'b')) return fmi3Error;
    for (size_t i = 0; i < n; i++) v[i] = frame_value(s, vr[i]) != 0.0;
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Boolean v[], size_t nv) {
    Instance *s = (Instance *)c;
    if (!scalars(s, n, nv) || !frame_writable(s, vr, n, 'b')) return fmi3Error;
    for (size_t i = 0; i < n; i++) s->v[vr[i]] = v[i] ? 1.0 : 0.0;
    return OK(frame_changed(s, vr, n));
}
fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    Instance *s = (Instance *)c;
    return OK(scalars(s, n, nv) && frame_readable(s, vr, n, 's') && frame_strings(s, vr, n, v));
}
fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv) {
    Instance *s = (Instance *)c;
    return OK(scalars(s, n, nv) && frame_writable(s, vr, n, 's') && frame_set_strings(s, vr, n, v));
}

/* the types this FMU has no variables of: zero values accepted, any other number refused */
#define NO_VARIABLES(T)                                                                                     \
    fmi3Status fmi3Get##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3##T v[], size_t nv) { \
        (void)vr; (void)v; (void)nv; return OK(frame_none((Instance *)c, n, #T));                            \
    }                                                                                                       \
    fmi3Status fmi3Set##T(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3##T v[], size_t nv) { \
        (void)vr; (void)v; (void)nv; return OK(frame_none((Instance *)c, n, #T));                            \
    }
NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(Int32)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)
fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[], size_t nv) {
    (void)vr; (void)sizes; (void)v; (void)nv; return OK(frame_none((Instance *)c, n, "Binary"));
}
fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    (void)vr; (void)sizes; (void)v; (void)nv; return OK(frame_none((Instance *)c, n, "Binary"));
}
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[]) {
    (void)vr; (void)v; return OK(frame_none((Instance *)c, n, "Clock"));
}
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[]) {
    (void)vr; (void)v; return OK(frame_none((Instance *)c, n, "Clock"));
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean noSetPrior, fmi3Boolean *eventNeeded,
                      fmi3Boolean *terminate, fmi3Boolean *earlyReturn, fmi3Float64 *lastTime) {
    Instance *s = (Instance *)c;
    int ok = frame_step(s, t, h);
    (void)noSetPrior;
    if (eventNeeded) *eventNeeded = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (earlyReturn) *earlyReturn = fmi3False;
    if (lastTime) *lastTime = ok ? t + h : t;
    return OK(ok);
}

/* not supported: event mode, configuration mode, clocks, FMU state, derivatives, dependencies at run time */
fmi3Status fmi3EnterEventMode(fmi3Instance c) { return unsupported(c, "event mode"); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { return unsupported(c, "event mode"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { return unsupported(c, "event mode"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *needUpdate, fmi3Boolean *terminate, fmi3Boolean *nominalsChanged,
                                    fmi3Boolean *valuesChanged, fmi3Boolean *nextDefined, fmi3Float64 *next) {
    (void)needUpdate; (void)terminate; (void)nominalsChanged; (void)valuesChanged; (void)nextDefined; (void)next;
    return unsupported(c, "event mode");
}
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { return unsupported(c, "configuration mode"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { return unsupported(c, "configuration mode"); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 iv[],
                                  fmi3IntervalQualifier q[]) { (void)vr; (void)n; (void)iv; (void)q; return unsupported(c, "a clock"); }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 k[], fmi3UInt64 r[],
                                   fmi3IntervalQualifier q[]) { (void)vr; (void)n; (void)k; (void)r; (void)q; return unsupported(c, "a clock"); }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 sh[]) {
    (void)vr; (void)n; (void)sh; return unsupported(c, "a clock");
}
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3UInt64 k[], fmi3UInt64 r[]) {
    (void)vr; (void)n; (void)k; (void)r; return unsupported(c, "a clock");
}
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 iv[]) {
    (void)vr; (void)n; (void)iv; return unsupported(c, "a clock");
}
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 k[],
                                   const fmi3UInt64 r[]) { (void)vr; (void)n; (void)k; (void)r; return unsupported(c, "a clock"); }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 sh[]) {
    (void)vr; (void)n; (void)sh; return unsupported(c, "a clock");
}
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3UInt64 k[],
                                const fmi3UInt64 r[]) { (void)vr; (void)n; (void)k; (void)r; return unsupported(c, "a clock"); }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference clock, fmi3Float64 t) {
    (void)clock; (void)t; return unsupported(c, "scheduled execution");
}
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n) {
    (void)vr; (void)n; return unsupported(c, "asking for dependencies (the modelDescription states them)");
}
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent, size_t elemDep[],
                                       fmi3ValueReference independents[], size_t elemInd[], fmi3DependencyKind kinds[],
                                       size_t n) {
    (void)dependent; (void)elemDep; (void)independents; (void)elemInd; (void)kinds; (void)n;
    return unsupported(c, "asking for dependencies (the modelDescription states them)");
}
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *st) { (void)st; return unsupported(c, "FMU state"); }
fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState st) { (void)st; return unsupported(c, "FMU state"); }
fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *st) { (void)st; return unsupported(c, "FMU state"); }
fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState st, size_t *n) { (void)st; (void)n; return unsupported(c, "FMU state"); }
fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState st, fmi3Byte b[], size_t n) {
    (void)st; (void)b; (void)n; return unsupported(c, "FMU state");
}
fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *st) {
    (void)b; (void)n; (void)st; return unsupported(c, "FMU state");
}
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                        size_t nk, const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nz) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nz; return unsupported(c, "a derivative");
}
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu, const fmi3ValueReference k[],
                                    size_t nk, const fmi3Float64 seed[], size_t ns, fmi3Float64 sens[], size_t nz) {
    (void)u; (void)nu; (void)k; (void)nk; (void)seed; (void)ns; (void)sens; (void)nz; return unsupported(c, "a derivative");
}
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Int32 orders[],
                                    fmi3Float64 v[], size_t nv) {
    (void)vr; (void)n; (void)orders; (void)v; (void)nv; return unsupported(c, "an output derivative");
}
/* Model Exchange only: this FMU has no such interface */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { return unsupported(c, "model exchange"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean noSetPrior, fmi3Boolean *enterEvent, fmi3Boolean *terminate) {
    (void)noSetPrior; (void)enterEvent; (void)terminate; return unsupported(c, "model exchange");
}
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; return unsupported(c, "model exchange"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n) { (void)x; (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 dx[], size_t n) { (void)dx; (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 z[], size_t n) { (void)z; (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) { (void)x; (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n) { (void)x; (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n) { (void)n; return unsupported(c, "model exchange"); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n) { (void)n; return unsupported(c, "model exchange"); }
