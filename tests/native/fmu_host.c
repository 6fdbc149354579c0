/* A minimal FMI 2.0 co-simulation host in C: dlopen an FMU's binary, instantiate, step, read,
 * free and dlclose, as a C or C++ master or a compliance checker does.
 *
 * usage: fmu_host LIB RESOURCE_URI GUID STEP N [ARG]...
 *
 *   set:VR=VALUE   a Real input, set before every step
 *   str:VR=TEXT    a String parameter, set after fmi2Instantiate, before initialisation
 *   get:VR         a Real output, printed as "VR VALUE" after the last step
 *   repeat:K       the whole life cycle (dlopen .. dlclose) K times in this process
 *   keep           no dlclose (the library stays loaded until the process exits)
 *
 * Does N steps of STEP seconds from t = 0, then fmi2Terminate, fmi2FreeInstance and dlclose.
 * On stdout: the outputs, "terminated" once fmi2Terminate returned OK, "unloaded K" once the K-th
 * dlclose returned; so a caller tells a crash during the run, in fmi2FreeInstance or dlclose, and
 * at exit apart. Exits 2 if the library does not load (dlerror() on
 * stderr), 1 if an FMI call fails or fmi2Instantiate returns NULL (after dlclose), 0 otherwise.
 * FMI log messages go to stderr as "[instance status category] message". Uses only the FMI 2.0
 * C API, no Python.
 */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Component;
typedef unsigned int ValueRef;
typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocateMemory)(size_t, size_t);
    void (*freeMemory)(void *);
    void (*stepFinished)(void *, int);
    void *componentEnvironment;
} Callbacks;

typedef Component (*InstantiateFn)(const char *, int, const char *, const char *,
                                   const Callbacks *, int, int);
typedef int (*SetupFn)(Component, int, double, double, int, double);
typedef int (*ModeFn)(Component);
typedef int (*SetRealFn)(Component, const ValueRef *, size_t, const double *);
typedef int (*GetRealFn)(Component, const ValueRef *, size_t, double *);
typedef int (*StringFn)(Component, const ValueRef *, size_t, const char *const *);
typedef int (*DoStepFn)(Component, double, double, int);
typedef void (*FreeFn)(Component);

#define MAX_ARGS 32

typedef struct {
    const char *lib, *uri, *guid;
    double h;
    long n;
    ValueRef in_vr[MAX_ARGS], out_vr[MAX_ARGS], str_vr[MAX_ARGS];
    double in_val[MAX_ARGS];
    const char *str_val[MAX_ARGS];
    size_t n_in, n_out, n_str;
} Run;

static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    va_list ap;
    (void)env;
    va_start(ap, msg);
    fprintf(stderr, "[%s %d %s] ", name ? name : "?", status, cat ? cat : "");
    vfprintf(stderr, msg, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static void *sym(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "missing %s: %s\n", name, dlerror());
        exit(2);
    }
    return f;
}

#define CHECK(call, what)                                            \
    do {                                                             \
        int st_ = (call);                                            \
        if (st_ > 1) {                                               \
            fprintf(stderr, "%s failed with status %d\n", what, st_); \
            return 1;                                                \
        }                                                            \
    } while (0)

/* Instantiate .. free on an opened library; 0 or 1 as main's exit status. */
static int simulate(void *lib, const Run *r) {
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    Component c = ((InstantiateFn)sym(lib, "fmi2Instantiate"))("host", 1, r->guid, r->uri, &cb, 0, 1);
    if (!c) {
        fprintf(stderr, "fmi2Instantiate returned NULL\n");
        return 1;
    }
    SetRealFn set_real = (SetRealFn)sym(lib, "fmi2SetReal");
    GetRealFn get_real = (GetRealFn)sym(lib, "fmi2GetReal");
    DoStepFn do_step = (DoStepFn)sym(lib, "fmi2DoStep");
    double out_val[MAX_ARGS];
    if (r->n_str) CHECK(((StringFn)sym(lib, "fmi2SetString"))(c, r->str_vr, r->n_str, r->str_val),
                        "fmi2SetString");
    CHECK(((SetupFn)sym(lib, "fmi2SetupExperiment"))(c, 0, 0.0, 0.0, 1, r->h * r->n),
          "fmi2SetupExperiment");
    CHECK(((ModeFn)sym(lib, "fmi2EnterInitializationMode"))(c), "fmi2EnterInitializationMode");
    CHECK(((ModeFn)sym(lib, "fmi2ExitInitializationMode"))(c), "fmi2ExitInitializationMode");
    for (long k = 0; k < r->n; k++) {
        if (r->n_in) CHECK(set_real(c, r->in_vr, r->n_in, r->in_val), "fmi2SetReal");
        CHECK(do_step(c, k * r->h, r->h, 1), "fmi2DoStep");
    }
    if (r->n_out) CHECK(get_real(c, r->out_vr, r->n_out, out_val), "fmi2GetReal");
    for (size_t i = 0; i < r->n_out; i++) printf("%u %.17g\n", r->out_vr[i], out_val[i]);
    CHECK(((ModeFn)sym(lib, "fmi2Terminate"))(c), "fmi2Terminate");
    printf("terminated\n");
    fflush(stdout);
    ((FreeFn)sym(lib, "fmi2FreeInstance"))(c);
    return 0;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s LIB RESOURCE_URI GUID STEP N [set:VR=V|str:VR=S|get:VR|repeat:K|keep]...\n",
                argv[0]);
        return 2;
    }
    Run r = {argv[1], argv[2], argv[3], atof(argv[4]), atol(argv[5]), {0}, {0}, {0}, {0}, {0}, 0, 0, 0};
    long repeat = 1;
    int keep = 0;
    for (int i = 6; i < argc; i++) {
        char *eq = strchr(argv[i], '=');
        if (strncmp(argv[i], "set:", 4) == 0 && eq && r.n_in < MAX_ARGS) {
            r.in_vr[r.n_in] = (ValueRef)atol(argv[i] + 4);
            r.in_val[r.n_in++] = atof(eq + 1);
        } else if (strncmp(argv[i], "str:", 4) == 0 && eq && r.n_str < MAX_ARGS) {
            r.str_vr[r.n_str] = (ValueRef)atol(argv[i] + 4);
            r.str_val[r.n_str++] = eq + 1;
        } else if (strncmp(argv[i], "get:", 4) == 0 && r.n_out < MAX_ARGS) {
            r.out_vr[r.n_out++] = (ValueRef)atol(argv[i] + 4);
        } else if (strncmp(argv[i], "repeat:", 7) == 0) {
            repeat = atol(argv[i] + 7);
        } else if (strcmp(argv[i], "keep") == 0) {
            keep = 1;
        } else {
            fprintf(stderr, "bad argument: %s\n", argv[i]);
            return 2;
        }
    }
    for (long k = 1; k <= repeat; k++) {
        void *lib = dlopen(r.lib, RTLD_NOW | RTLD_LOCAL);
        if (!lib) {
            fprintf(stderr, "dlopen: %s\n", dlerror());
            return 2;
        }
        int status = simulate(lib, &r);
        fflush(stdout);
        if (keep) return status;
        if (dlclose(lib) != 0) {
            fprintf(stderr, "dlclose: %s\n", dlerror());
            return 1;
        }
        printf("unloaded %ld\n", k);
        fflush(stdout);
        if (status) return status;
    }
    return 0;
}
