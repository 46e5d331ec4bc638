/* The engine's compiled stepping loop (fastpath.py builds it with the system C compiler).
 *
 * It runs communication points k0 .. k1-1 of a fixed-step plan exactly as the Python loop of
 * master.py does, calling the FMUs' FMI 2.0 or 3.0 functions through their pointers: at each point
 * t_k = t0 + k h, for every instance due (k % multiple == 0) in evaluation order its early inputs
 * are set and its outputs read (a non-finite output stops), then every due instance's late inputs
 * are set; the limits are checked; at a logged point (k % every == 0) every output buffer is
 * copied into the next row of `rows`; then every due instance steps doStep(t_k + offset,
 * multiple h). Inputs are copies, unit conversions (a * src + b) and event manipulations: a program
 * of terms (set, add, sine, ramp) applied to the unmanipulated value in the order and with the operations
 * of events.py, so the values are the Python loop's bit for bit (the caller ends a block where a
 * manipulation changes form).
 *
 * Values of the other FMI types a double holds exactly (Float32, 8-, 16- and 32-bit integers,
 * Booleans) are exchanged through doubles: an input batch of them converts its doubles before its
 * set calls as the Python loop's int()/float() and ctypes do (an integer keeps the low bits of the
 * truncated value, an FMI 3.0 Boolean is whether that is nonzero), and the typed outputs are read
 * into doubles after the doubles, logged after them in the row.
 *
 * Returns 0 when every point ran, else what stopped it at point *k: 1 a set failed, 2 a get
 * failed, 3 a non-finite output, 4 a limit, 5 a doStep failed, 6 the rows are full or the call
 * has used its wall-time budget (point *k not run: the caller continues there, after it has seen
 * whether a stop was requested), 7 an FMI 3.0 doStep asked to terminate or returned early (its
 * flags and last successful time in the instance's own variables), 8 a non-finite value for an
 * integer or Boolean input (Python's int() refuses it); *who is the instance (or limit)
 * index, *batch the input batch of a failed set (early ones first, then late ones) or which get
 * failed (0 the doubles, 1 the typed outputs) and *status the FMI status.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>
#include <time.h>

typedef int (*SetReal)(void *, const unsigned *, size_t, const double *);         /* FMI 2.0 */
typedef int (*GetReal)(void *, const unsigned *, size_t, double *);
typedef int (*DoStep)(void *, double, double, int);
typedef int (*SetFloat64)(void *, const unsigned *, size_t, const double *, size_t); /* FMI 3.0 */
typedef int (*GetFloat64)(void *, const unsigned *, size_t, double *, size_t);
typedef int (*DoStep3)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {                /* an event's term on a manipulated input (events.py terms_over) */
    int kind;                   /* 0 set: v = c; 1 add: v += c; 2 sine: v += c sin(w (t - te) + ph); */
    double c, w, te, ph;        /* 3 ramp: v = c + (w - c) f, f = (t - te) / ph clipped to [0, 1] */
} Term;

typedef struct {
    int j;
    int mode;                   /* 0 copy: v = *src; 1 affine: v = a *src + b; 2 constant: v = b */
    const double *src;
    double a, b;
    const Term *terms;          /* then these, in order (manipulated inputs) */
    int nterms;
} Op;

/* the FMI types of typed values, and how a double converts to each */
enum { T_FLOAT32, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_BOOL };
typedef int (*SetTyped2)(void *, const unsigned *, size_t, const void *);           /* FMI 2.0 */
typedef int (*GetTyped2)(void *, const unsigned *, size_t, void *);
typedef int (*SetTyped3)(void *, const unsigned *, size_t, const void *, size_t);   /* FMI 3.0 */
typedef int (*GetTyped3)(void *, const unsigned *, size_t, void *, size_t);

typedef struct {                /* the variables of one FMI type other than the doubles in a batch */
    int type;                   /* T_* */
    void *fn;                   /* that type's set (input batch) or get (outputs) function */
    const unsigned *vrs;
    size_t n;
    const long *idx;            /* where each value sits in the batch's doubles */
    void *buf;                  /* the values in that type */
} Typed;

typedef struct {
    const unsigned *vrs;
    size_t n;                   /* doubles set in one call (0 for a batch of typed values) */
    double *values;
    const Op *ops;
    int nops;
    const Typed *typed;         /* typed values: values[idx] converted and set, group by group */
    int ntyped;
} Batch;

typedef struct {
    void *comp;
    int fmi;                    /* 2 or 3: which types set, get and step have */
    void *set;
    void *get;
    void *step;
    bool *event, *terminate, *returned;  /* FMI 3.0 doStep's eventHandlingNeeded, terminateSimulation, */
    double *last;                        /* earlyReturn and lastSuccessfulTime (the instance's own) */
    const unsigned *out_vrs;
    size_t nout;
    double *out;
    const Typed *tout;          /* typed outputs, read into tvals[idx] after the doubles */
    int ntout;
    double *tvals;
    size_t ntvals;
    const Batch *early;
    int nearly;
    const Batch *late;
    int nlate;
    long multiple;
} Inst;

typedef struct {
    const double *x;
    double bound;
} Limit;

typedef struct {
    const Inst *inst;
    int ninst;
    const Limit *limits;
    int nlimits;
    double t0, h, offset;
    long every;
    double *rows;               /* logged points, each the concatenated output buffers */
    long row_capacity;
    long rowlen;
    double budget;              /* [s] wall time per call, checked every BUDGET_POINTS points */
} Plan;

#define BUDGET_POINTS 32

static double seconds(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* x as Python's int(x) stored into an integer of `bits` bits by ctypes: the low bits of trunc(x) */
static unsigned long low_bits(double x, int bits) {
    double m = ldexp(1.0, bits), r = fmod(trunc(x), m);   /* exact */
    return (unsigned long)(r < 0 ? r + m : r);
}

/* the typed values of group g from `values` (doubles): 0 when one of them is not finite */
static int to_typed(const Typed *g, const double *values) {
    for (size_t i = 0; i < g->n; i++) {
        double x = values[g->idx[i]];
        if (g->type == T_FLOAT32) { ((float *)g->buf)[i] = (float)x; continue; }
        if (!isfinite(x)) return 0;
        switch (g->type) {
            case T_INT8: ((signed char *)g->buf)[i] = (signed char)low_bits(x, 8); break;
            case T_UINT8: ((unsigned char *)g->buf)[i] = (unsigned char)low_bits(x, 8); break;
            case T_INT16: ((short *)g->buf)[i] = (short)low_bits(x, 16); break;
            case T_UINT16: ((unsigned short *)g->buf)[i] = (unsigned short)low_bits(x, 16); break;
            case T_INT32: ((int *)g->buf)[i] = (int)low_bits(x, 32); break;
            case T_UINT32: ((unsigned *)g->buf)[i] = (unsigned)low_bits(x, 32); break;
            default: ((bool *)g->buf)[i] = trunc(x) != 0.0;
        }
    }
    return 1;
}

/* group g's typed values into `values` (doubles) */
static void from_typed(const Typed *g, double *values) {
    for (size_t i = 0; i < g->n; i++) {
        double *v = &values[g->idx[i]];
        switch (g->type) {
            case T_FLOAT32: *v = ((const float *)g->buf)[i]; break;
            case T_INT8: *v = ((const signed char *)g->buf)[i]; break;
            case T_UINT8: *v = ((const unsigned char *)g->buf)[i]; break;
            case T_INT16: *v = ((const short *)g->buf)[i]; break;
            case T_UINT16: *v = ((const unsigned short *)g->buf)[i]; break;
            case T_INT32: *v = ((const int *)g->buf)[i]; break;
            case T_UINT32: *v = ((const unsigned *)g->buf)[i]; break;
            default: *v = ((const bool *)g->buf)[i];
        }
    }
}

/* 0 on success, else the stop code (1 a set failed, 8 a value has no integer) */
static int set_typed(const Inst *in, const Batch *x, int *status) {
    for (int g = 0; g < x->ntyped; g++) {
        const Typed *y = &x->typed[g];
        if (!to_typed(y, x->values)) return 8;
        int s = in->fmi == 3 ? ((SetTyped3)y->fn)(in->comp, y->vrs, y->n, y->buf, y->n)
                             : ((SetTyped2)y->fn)(in->comp, y->vrs, y->n, y->buf);
        if (s > 1) { *status = s; return 1; }
    }
    return 0;
}

static int get_typed(const Inst *in, int *status) {
    for (int g = 0; g < in->ntout; g++) {
        const Typed *y = &in->tout[g];
        int s = in->fmi == 3 ? ((GetTyped3)y->fn)(in->comp, y->vrs, y->n, y->buf, y->n)
                             : ((GetTyped2)y->fn)(in->comp, y->vrs, y->n, y->buf);
        if (s > 1) { *status = s; return 0; }
        from_typed(y, in->tvals);
    }
    return 1;
}

/* 0 when every batch was set, else the stop code */
static int apply(const Inst *in, const Batch *b, int nb, double t, int *batch, int *status) {
    for (int i = 0; i < nb; i++) {
        *batch = i;
        const Batch *x = &b[i];
        for (int o = 0; o < x->nops; o++) {
            const Op *op = &x->ops[o];
            double v = op->mode == 0 ? *op->src : op->mode == 1 ? op->a * *op->src + op->b : op->b;
            for (int k = 0; k < op->nterms; k++) {
                const Term *e = &op->terms[k];
                if (e->kind == 0) v = e->c;
                else if (e->kind == 1) v += e->c;
                else if (e->kind == 2) v += e->c * sin(e->w * (t - e->te) + e->ph);
                else {
                    double f = (t - e->te) / e->ph;
                    f = f > 0.0 ? f : 0.0;  /* as event_kinds.apply_term: min(max(f, 0.0), 1.0) */
                    f = f < 1.0 ? f : 1.0;
                    v = e->c + (e->w - e->c) * f;
                }
            }
            x->values[op->j] = v;
        }
        if (x->n) {
            int s = in->fmi == 3 ? ((SetFloat64)in->set)(in->comp, x->vrs, x->n, x->values, x->n)
                                 : ((SetReal)in->set)(in->comp, x->vrs, x->n, x->values);
            if (s > 1) { *status = s; return 1; }
        }
        if (x->ntyped) {
            int code = set_typed(in, x, status);
            if (code) return code;
        }
    }
    return 0;
}

int fp_run(const Plan *p, long k0, long k1, long *k_out, int *who, int *batch, int *status, long *nrows) {
    long rows = 0;
    double until = seconds() + p->budget;
    *status = 0;
    for (long k = k0; k < k1; k++) {
        double t = p->t0 + k * p->h;
        int log = k % p->every == 0;
        *k_out = k;
        if (log && rows == p->row_capacity) { *nrows = rows; return 6; }
        if ((k - k0) % BUDGET_POINTS == BUDGET_POINTS - 1 && seconds() >= until) { *nrows = rows; return 6; }
        for (int i = 0; i < p->ninst; i++) {
            const Inst *in = &p->inst[i];
            if (k % in->multiple) continue;
            *who = i;
            int code = apply(in, in->early, in->nearly, t, batch, status);
            if (code) { *nrows = rows; return code; }
            if (in->nout) {
                int s = in->fmi == 3 ? ((GetFloat64)in->get)(in->comp, in->out_vrs, in->nout, in->out, in->nout)
                                     : ((GetReal)in->get)(in->comp, in->out_vrs, in->nout, in->out);
                double sum = 0.0;
                if (s > 1) { *status = s; *batch = 0; *nrows = rows; return 2; }
                for (size_t j = 0; j < in->nout; j++) sum += in->out[j];
                if (!isfinite(sum)) { *nrows = rows; return 3; }
            }
            if (in->ntout && !get_typed(in, status)) { *batch = 1; *nrows = rows; return 2; }
        }
        for (int i = 0; i < p->ninst; i++) {
            const Inst *in = &p->inst[i];
            if (k % in->multiple) continue;
            *who = i;
            int code = apply(in, in->late, in->nlate, t, batch, status);
            if (code) { *batch += in->nearly; *nrows = rows; return code; }
        }
        for (int l = 0; l < p->nlimits; l++) {
            double x = *p->limits[l].x;
            if (x > p->limits[l].bound || x < -p->limits[l].bound) { *who = l; *nrows = rows; return 4; }
        }
        if (log) {
            double *row = p->rows + rows * p->rowlen;
            for (int i = 0; i < p->ninst; i++) {
                memcpy(row, p->inst[i].out, p->inst[i].nout * sizeof(double));
                row += p->inst[i].nout;
                if (p->inst[i].ntvals) memcpy(row, p->inst[i].tvals, p->inst[i].ntvals * sizeof(double));
                row += p->inst[i].ntvals;
            }
            rows++;
        }
        for (int i = 0; i < p->ninst; i++) {
            const Inst *in = &p->inst[i];
            if (k % in->multiple) continue;
            *who = i;
            double tf = t + p->offset, hf = in->multiple * p->h;
            int s;
            if (in->fmi == 3) {
                s = ((DoStep3)in->step)(in->comp, tf, hf, true, in->event, in->terminate, in->returned, in->last);
                if (s <= 2 && (*in->terminate || *in->returned)) { *status = s; *nrows = rows; return 7; }
            } else {
                s = ((DoStep)in->step)(in->comp, tf, hf, 1);
            }
            if (s > 1) { *status = s; *nrows = rows; return 5; }
        }
    }
    *nrows = rows;
    return 0;
}

/* Logged rows laid out as records (row_layout.py): for each of n rows, the `size` bytes of
   `templ`, then at byte offset at[j] an item of kind[j]: 0 the row's value in column src[j],
   1 the row's time ts[r] [s], 2 its integer time ns[r] (8 bytes each), 3 the counter first + r
   (4 bytes); in the machine's byte order. */
void fp_layout(long n, long size, const unsigned char *templ, int nitems, const long *at, const int *kind,
               const long *src, const double *rows, long rowlen, const double *ts,
               const unsigned long long *ns, unsigned int first, unsigned char *out) {
    for (long r = 0; r < n; r++) {
        unsigned char *rec = out + r * size;
        const double *row = rows + r * rowlen;
        unsigned int count = first + (unsigned int)r;
        memcpy(rec, templ, size);
        for (int j = 0; j < nitems; j++) {
            unsigned char *p = rec + at[j];
            if (kind[j] == 0) memcpy(p, row + src[j], 8);
            else if (kind[j] == 1) memcpy(p, ts + r, 8);
            else if (kind[j] == 2) memcpy(p, ns + r, 8);
            else memcpy(p, &count, 4);
        }
    }
}
