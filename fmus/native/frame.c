/* The part of every native FMU of amb-cosim that does not depend on the FMI version (see
 * amb_frame.h): values, starts, checks, stepping, and the frame's helpers of amb_native.h.
 *
 * Semantics shared with the pythonfmu twins: values may be set before initialization (starts
 * and parameters) and after it (inputs, tunable parameters: the model's after_set hook decides);
 * outputs are evaluated from the present state and inputs when they are read; a failing step
 * or initialization fails with its reason in the log. No FMU state, no derivatives.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "amb_frame.h"
#include "model.h"

void amb_log(Instance *c, int status, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    if (!c->emit) return;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    c->emit(c, status, msg);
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
        amb_log(c, AMB_ERROR, "step %s s is not a multiple of the sample period Ts = %s s", amb_repr(h, b1),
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

Instance *frame_new(const char *name, void (*emit)(Instance *, int, const char *), void (*logger)(void),
                    void *environment) {
    Instance *c = (Instance *)calloc(1, sizeof(Instance));
    if (!c) return NULL;
    c->emit = emit;
    c->logger = logger;
    c->environment = environment;
    snprintf(c->name, sizeof c->name, "%s", name ? name : "");
    c->v = (double *)calloc(NVARS, sizeof(double));
    c->s = (char **)calloc(NVARS, sizeof(char *));
    c->state = calloc(1, model_state_size);
    if (!c->v || !c->s || !c->state) {
        amb_log(c, AMB_ERROR, "out of memory");
        frame_free(c);
        return NULL;
    }
    set_starts(c);
    c->dirty = 1;
    return c;
}

void frame_free(Instance *c) {
    if (!c) return;
    free(c->state);
    if (c->s) for (int i = 0; i < NVARS; i++) free(c->s[i]);
    free(c->s);
    free(c->v);
    free(c);
}

int frame_token_is_ours(const char *token) { return token && strcmp(token, MODEL_TOKEN) == 0; }

static int refresh(Instance *c) {
    if (c->initialized && c->dirty) {
        if (!model_outputs(c)) return 0;
        c->dirty = 0;
    }
    return 1;
}

int frame_init(Instance *c) {
    if (!model_init(c)) return 0;
    c->initialized = 1;
    c->dirty = 1;
    return refresh(c);
}

void frame_reset(Instance *c) {
    memset(c->state, 0, model_state_size);
    set_starts(c);
    c->initialized = 0;
    c->dirty = 1;
}

int frame_step(Instance *c, double t, double h) {
    if (!c->initialized) { amb_log(c, AMB_ERROR, "doStep before initialization"); return 0; }
    if (!model_step(c, t, h)) return 0;
    c->time = t + h;
    c->dirty = 1;
    return 1;
}

static int check_vr(Instance *c, const amb_vr vr[], size_t n, char kind, int setting) {
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= NVARS || VAR_KIND[vr[i]] != kind) {
            amb_log(c, AMB_ERROR, "value reference %u is not a variable of this type", (unsigned)vr[i]);
            return 0;
        }
        if (setting && VAR_CAUS[vr[i]] != 'i' && VAR_CAUS[vr[i]] != 'p') {
            amb_log(c, AMB_ERROR, "value reference %u is not an input or parameter", (unsigned)vr[i]);
            return 0;
        }
    }
    return 1;
}

int frame_readable(Instance *c, const amb_vr vr[], size_t n, char kind) {
    return check_vr(c, vr, n, kind, 0) && (kind == 's' || refresh(c));
}

int frame_writable(Instance *c, const amb_vr vr[], size_t n, char kind) { return check_vr(c, vr, n, kind, 1); }

double frame_value(const Instance *c, amb_vr vr) { return VAR_CAUS[vr] == 't' ? c->time : c->v[vr]; }

int frame_changed(Instance *c, const amb_vr vr[], size_t n) {
    c->dirty = 1;
    return !c->initialized || model_after_set(c, vr, n);
}

int frame_set_strings(Instance *c, const amb_vr vr[], size_t n, const char *const values[]) {
    if (c->initialized) { amb_log(c, AMB_ERROR, "String parameters are fixed after initialization"); return 0; }
    for (size_t i = 0; i < n; i++) {
        const char *v = values[i] ? values[i] : "";
        char *copy = (char *)malloc(strlen(v) + 1);
        if (!copy) { amb_log(c, AMB_ERROR, "out of memory"); return 0; }
        strcpy(copy, v);
        free(c->s[vr[i]]);
        c->s[vr[i]] = copy;
    }
    return 1;
}

int frame_strings(const Instance *c, const amb_vr vr[], size_t n, const char *out[]) {
    for (size_t i = 0; i < n; i++) out[i] = c->s[vr[i]] ? c->s[vr[i]] : "";
    return 1;
}

int frame_none(Instance *c, size_t n, const char *type) {
    if (n) amb_log(c, AMB_ERROR, "this FMU has no %s variables", type);
    return n == 0;
}
