/* What the two FMI shells (fmi2_shell.c, fmi3_shell.c) share, implemented in frame.c on the model
 * hooks of amb_native.h and the variable table of the generated model.h: one instance's life
 * (allocation, starts, initialization, reset, stepping) and its values by value reference, with
 * the checks both standards ask for. Each function returns 1 on success, 0 on failure (logged). */
#ifndef AMB_FRAME_H
#define AMB_FRAME_H

#include "amb_native.h"

/* a new instance named `name` with every variable at its start value, or NULL (out of memory);
 * `emit`, `logger` and `environment`: the shell's logging (see Instance) */
Instance *frame_new(const char *name, void (*emit)(Instance *, int, const char *), void (*logger)(void),
                    void *environment);
void frame_free(Instance *c);
/* whether `token` is this build's GUID (FMI 2.0) or instantiation token (FMI 3.0) */
int frame_token_is_ours(const char *token);
int frame_init(Instance *c);               /* leave initialization: build the model from its parameters */
void frame_reset(Instance *c);             /* back to the state after instantiation */
int frame_step(Instance *c, double t, double h);
/* `n` value references of kind `kind` ('r' Real/Float64, 'b' Boolean, 's' String); `setting`:
 * each is an input or a parameter. Reading also brings the outputs up to date. */
int frame_readable(Instance *c, const amb_vr vr[], size_t n, char kind);
int frame_writable(Instance *c, const amb_vr vr[], size_t n, char kind);
double frame_value(const Instance *c, amb_vr vr);     /* a Real or Boolean (0/1); `time` is the instance's time */
/* after the shell wrote values c->v[vr[i]] (Booleans as 0/1) checked by frame_writable */
int frame_changed(Instance *c, const amb_vr vr[], size_t n);
int frame_set_strings(Instance *c, const amb_vr vr[], size_t n, const char *const values[]);
int frame_strings(const Instance *c, const amb_vr vr[], size_t n, const char *out[]);  /* after frame_readable */
/* a refusal of `n` values of a type this FMU has no variables of (0 values: accepted) */
int frame_none(Instance *c, size_t n, const char *type);

#endif
