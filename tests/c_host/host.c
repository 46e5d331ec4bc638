/* A plain C host for a single-input single-output FMI 2.0 co-simulation FMU: no Python anywhere.
 * Usage: host LIBRARY GUID H STEPS U   -- loads LIBRARY with dlopen, instantiates it, sets the input
 * (value reference 0) to U at every step, does STEPS steps of H seconds and prints the output
 * (value reference 1) at t = 0, H, 2H, ... one per line. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

typedef void *Comp;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*freeMemory)(void *);
    void *stepFinished;
    void *env;
} Callbacks;

static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    va_list ap;
    (void)env;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d %s] ", name, status, cat);
    vfprintf(stderr, msg, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

typedef Comp (*Instantiate)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef int (*Setup)(Comp, int, double, double, int, double);
typedef int (*Mode)(Comp);
typedef int (*SetReal)(Comp, const unsigned *, size_t, const double *);
typedef int (*GetReal)(Comp, const unsigned *, size_t, double *);
typedef int (*DoStep)(Comp, double, double, int);
typedef void (*Free)(Comp);

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) { fprintf(stderr, "missing %s\n", name); exit(2); }
    return f;
}

int main(int argc, char **argv) {
    if (argc != 6) { fprintf(stderr, "usage: host LIBRARY GUID H STEPS U\n"); return 2; }
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { fprintf(stderr, "dlopen: %s\n", dlerror()); return 2; }
    double h = atof(argv[3]), u = atof(argv[5]);
    long steps = atol(argv[4]);
    Instantiate fmi2Instantiate = (Instantiate)sym(lib, "fmi2Instantiate");
    Setup fmi2SetupExperiment = (Setup)sym(lib, "fmi2SetupExperiment");
    Mode fmi2EnterInitializationMode = (Mode)sym(lib, "fmi2EnterInitializationMode");
    Mode fmi2ExitInitializationMode = (Mode)sym(lib, "fmi2ExitInitializationMode");
    SetReal fmi2SetReal = (SetReal)sym(lib, "fmi2SetReal");
    GetReal fmi2GetReal = (GetReal)sym(lib, "fmi2GetReal");
    DoStep fmi2DoStep = (DoStep)sym(lib, "fmi2DoStep");
    Mode fmi2Terminate = (Mode)sym(lib, "fmi2Terminate");
    Free fmi2FreeInstance = (Free)sym(lib, "fmi2FreeInstance");
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    Comp c = fmi2Instantiate("host", 1 /* fmi2CoSimulation */, argv[2], "", &cb, 0, 0);
    if (!c) return 3;
    unsigned vin = 0, vout = 1;
    double y;
    if (fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) || fmi2EnterInitializationMode(c) || fmi2ExitInitializationMode(c))
        return 4;
    for (long k = 0; k <= steps; k++) {
        if (fmi2SetReal(c, &vin, 1, &u) || fmi2GetReal(c, &vout, 1, &y)) return 5;
        printf("%.17g\n", y);
        if (k < steps && fmi2DoStep(c, k * h, h, 1)) return 6;
    }
    fmi2Terminate(c);
    fmi2FreeInstance(c);
    return 0;
}
