/* A plain C host for an FMI 2.0 or 3.0 co-simulation FMU: no Python anywhere, no math library.
 * Usage: host 2|3 LIBRARY TOKEN H STEPS INPUTS OUTPUTS
 *   loads LIBRARY with dlopen, instantiates it (TOKEN: the GUID or instantiation token), sets
 *   INPUTS ("vr=value,vr=value", or "-" for none) before initialization and at every step, does
 *   STEPS steps of H seconds and prints the Real/Float64 OUTPUTS ("vr,vr,...") at t = 0, H, 2H, ...,
 *   one line per point, the values separated by spaces. */
#define _POSIX_C_SOURCE 200809L /* strdup, strtok_r */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAXV 256

typedef void *Comp;

/* FMI 2.0 */
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*freeMemory)(void *);
    void *stepFinished;
    void *env;
} Callbacks2;
typedef Comp (*Instantiate2)(const char *, int, const char *, const char *, const Callbacks2 *, int, int);
typedef int (*Setup2)(Comp, int, double, double, int, double);
typedef int (*SetReal2)(Comp, const unsigned *, size_t, const double *);
typedef int (*GetReal2)(Comp, const unsigned *, size_t, double *);
typedef int (*DoStep2)(Comp, double, double, int);

/* FMI 3.0 */
typedef void (*Log3)(void *, int, const char *, const char *);
typedef Comp (*Instantiate3)(const char *, const char *, const char *, bool, bool, bool, bool, const unsigned *, size_t,
                             void *, Log3, void *);
typedef int (*EnterInit3)(Comp, bool, double, double, bool, double);
typedef int (*Values3)(Comp, const unsigned *, size_t, double *, size_t);
typedef int (*DoStep3)(Comp, double, double, bool, bool *, bool *, bool *, double *);

typedef int (*Mode)(Comp);
typedef void (*Free)(Comp);

static void logger2(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    va_list ap;
    (void)env;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d %s] ", name, status, cat);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

static void logger3(void *env, int status, const char *cat, const char *msg) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", status, cat, msg);
}

static void *lib;
static const char *prefix;

static void *sym(const char *name) {
    char full[64];
    snprintf(full, sizeof full, "%s%s", prefix, name);
    void *f = dlsym(lib, full);
    if (!f) { fprintf(stderr, "missing %s\n", full); exit(2); }
    return f;
}

/* "vr=value,..." or "vr,..." into vrs (and values); returns the count */
static size_t parse(const char *text, unsigned vrs[], double values[]) {
    size_t n = 0;
    char *copy = strdup(text), *save = NULL;
    if (strcmp(text, "-") == 0) { free(copy); return 0; }
    for (char *tok = strtok_r(copy, ",", &save); tok && n < MAXV; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        vrs[n] = (unsigned)strtoul(tok, NULL, 10);
        if (values) values[n] = eq ? strtod(eq + 1, NULL) : 0.0;
        n++;
    }
    free(copy);
    return n;
}

int main(int argc, char **argv) {
    if (argc != 8) { fprintf(stderr, "usage: host 2|3 LIBRARY TOKEN H STEPS INPUTS OUTPUTS\n"); return 2; }
    int v3 = strcmp(argv[1], "3") == 0;
    lib = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    prefix = v3 ? "fmi3" : "fmi2";
    double h = strtod(argv[4], NULL), u[MAXV], y[MAXV];
    long steps = atol(argv[5]);
    unsigned vin[MAXV], vout[MAXV];
    size_t nin = parse(argv[6], vin, u), nout = parse(argv[7], vout, NULL);
    Comp c;
    Callbacks2 cb = {logger2, calloc, free, NULL, NULL};
    SetReal2 set2 = NULL;
    GetReal2 get2 = NULL;
    Values3 set3 = NULL, get3 = NULL;
    if (v3) {
        c = ((Instantiate3)sym("InstantiateCoSimulation"))("host", argv[3], "", false, false, false, false, NULL, 0, NULL,
                                                           logger3, NULL);
        set3 = (Values3)sym("SetFloat64");
        get3 = (Values3)sym("GetFloat64");
    } else {
        c = ((Instantiate2)sym("Instantiate"))("host", 1 /* fmi2CoSimulation */, argv[3], "", &cb, 0, 0);
        set2 = (SetReal2)sym("SetReal");
        get2 = (GetReal2)sym("GetReal");
    }
    if (!c) return 3;
#define SET() (v3 ? set3(c, vin, nin, u, nin) : set2(c, vin, nin, u))
#define GET() (v3 ? get3(c, vout, nout, y, nout) : get2(c, vout, nout, y))
    if (v3) {
        if (((EnterInit3)sym("EnterInitializationMode"))(c, false, 0.0, 0.0, false, 0.0) || SET()) return 4;
    } else if (((Setup2)sym("SetupExperiment"))(c, 0, 0.0, 0.0, 0, 0.0) || ((Mode)sym("EnterInitializationMode"))(c) ||
               SET()) {
        return 4;
    }
    if (((Mode)sym("ExitInitializationMode"))(c)) return 4;
    for (long k = 0; k <= steps; k++) {
        if (SET() || GET()) return 5;
        for (size_t i = 0; i < nout; i++) printf(i ? " %.17g" : "%.17g", y[i]);
        printf("\n");
        if (k < steps) {
            bool event, terminate, early;
            double last;
            int s = v3 ? ((DoStep3)sym("DoStep"))(c, k * h, h, true, &event, &terminate, &early, &last)
                       : ((DoStep2)sym("DoStep"))(c, k * h, h, 1);
            if (s) return 6;
        }
    }
    ((Mode)sym("Terminate"))(c);
    ((Free)sym("FreeInstance"))(c);
    return 0;
}
