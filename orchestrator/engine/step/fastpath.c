/* The engine's compiled stepping loop (fastpath.py builds it with the system C compiler).
 *
 * It runs communication points k0 .. k1-1 of a fixed-step plan exactly as the Python loop of
 * master.py does, calling the FMUs' FMI 2.0 or 3.0 functions through their pointers: at each point
 * t_k = t0 + k h, for every instance due (k % multiple == 0) in evaluation order its early inputs
 * are set and its outputs read (a non-finite output stops), then every due instance's late inputs
 * are set; the limits are checked; at a logged point (k % every == 0) every output buffer is
 * copied into the next row of `rows`; then every due instance steps doStep(t_k + offset,
 * multiple h). Inputs are copies, unit conversions (a * src + b) and event manipulations: a program
 * of terms (set, add, sine) applied to the unmanipulated value in the order and with the operations
 * of events.py, so the values are the Python loop's bit for bit (the caller ends a block where a
 * manipulation changes form).
 *
 * Returns 0 when every point ran, else what stopped it at point *k: 1 a set failed, 2 a get
 * failed, 3 a non-finite output, 4 a limit, 5 a doStep failed, 6 the rows are full or the call
 * has used its wall-time budget (point *k not run: the caller continues there, after it has seen
 * whether a stop was requested), 7 an FMI 3.0 doStep asked to terminate or returned early (its
 * flags and last successful time in the instance's own variables); *who is the instance (or limit)
 * index, *batch the input batch of a failed set (early ones first, then late ones) and *status the
 * FMI status.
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
    int kind;                   /* 0 set: v = c; 1 add: v += c; 2 sine: v += c sin(w (t - te) + ph) */
    double c, w, te, ph;
} Term;

typedef struct {
    int j;
    int mode;                   /* 0 copy: v = *src; 1 affine: v = a *src + b; 2 constant: v = b */
    const double *src;
    double a, b;
    const Term *terms;          /* then these, in order (manipulated inputs) */
    int nterms;
} Op;

typedef struct {
    const unsigned *vrs;
    size_t n;
    double *values;
    const Op *ops;
    int nops;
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
                else v += e->c * sin(e->w * (t - e->te) + e->ph);
            }
            x->values[op->j] = v;
        }
        if (x->n) {
            int s = in->fmi == 3 ? ((SetFloat64)in->set)(in->comp, x->vrs, x->n, x->values, x->n)
                                 : ((SetReal)in->set)(in->comp, x->vrs, x->n, x->values);
            if (s > 1) { *status = s; return 0; }
        }
    }
    return 1;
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
            if (!apply(in, in->early, in->nearly, t, batch, status)) { *nrows = rows; return 1; }
            if (in->nout) {
                int s = in->fmi == 3 ? ((GetFloat64)in->get)(in->comp, in->out_vrs, in->nout, in->out, in->nout)
                                     : ((GetReal)in->get)(in->comp, in->out_vrs, in->nout, in->out);
                double sum = 0.0;
                if (s > 1) { *status = s; *nrows = rows; return 2; }
                for (size_t j = 0; j < in->nout; j++) sum += in->out[j];
                if (!isfinite(sum)) { *nrows = rows; return 3; }
            }
        }
        for (int i = 0; i < p->ninst; i++) {
            const Inst *in = &p->inst[i];
            if (k % in->multiple) continue;
            *who = i;
            if (!apply(in, in->late, in->nlate, t, batch, status)) { *batch += in->nearly; *nrows = rows; return 1; }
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
