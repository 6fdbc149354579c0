/*
 * The master's inner loop in C: for a block of steps, per unit in stepping order,
 * gather inputs -> fmi2Set* -> fmi2DoStep -> fmi2Get* into the shared output buffers,
 * then copy the outputs into the block row the observers will see.
 *
 * Everything is laid out by orchestrator/stepper.py (ctypes structures mirroring the ones
 * below); this file only runs it. Calling FMI functions from Python through ctypes costs
 * about 0.2 us per argument, which for a 1 kHz loop of pythonfmu FMUs is a third of the
 * time; here the calls are plain C calls. The GIL stays held (the caller is Python and the
 * FMUs may be Python, too), and the loop stops at the first call whose status is worse than
 * fmi2Warning, reporting the unit, the call and the status.
 *
 * A unit may be FMI 3.0 (fmi_major 3): the same loop calls fmi3SetFloat64/Int32/Boolean,
 * fmi3DoStep and the gets in their FMI 3 forms (set3, do_step3, get3 below); FMI 2 units take
 * the branch they always took.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>
#include <time.h>

typedef int (*array_fn)(void *, const unsigned int *, size_t, void *);
typedef int (*step_fn)(void *, double, double, int);
typedef int (*bool_status_fn)(void *, int, int *);
/* FMI 3.0 (issue 14): values get a count after them; doStep returns four results through
   pointers (eventHandlingNeeded, terminateSimulation, earlyReturn: fmi3Boolean, C's one-byte
   bool; lastSuccessfulTime). set_fn/get_fn/do_step of an FMI 3 unit hold these, cast back here. */
typedef int (*array3_fn)(void *, const unsigned int *, size_t, void *, size_t);
typedef int (*step3_fn)(void *, double, double, bool, bool *, bool *, bool *, double *);

enum { K_REAL = 0, K_INT = 1, K_BOOL = 2, N_KINDS = 3 };
enum { CALL_SET = 0, CALL_DO_STEP = 3, CALL_GET = 4 }; /* set+kind, 3, get+kind */
enum { CALL_EARLY_RETURN = 7 }; /* FMI 3: doStep returned early, which was not allowed */
enum { FMI2_WARNING = 1, FMI2_DISCARD = 2 };   /* fmi2Status */
enum { FMI2_TERMINATED = 3 };                 /* fmi2StatusKind */

typedef struct {
    void *component;
    step_fn do_step;
    bool_status_fn bool_status; /* fmi2GetBooleanStatus, or NULL */
    long long step_every; /* stepped at steps n with n % step_every == 0 */
    array_fn set_fn[N_KINDS];
    const unsigned int *set_vr[N_KINDS];
    long long set_n[N_KINDS];
    void *set_buf[N_KINDS];             /* double* (real) or int* (int, bool) */
    void *set_last[N_KINDS];            /* what was last set: an unchanged set is skipped */
    long long set_primed[N_KINDS];      /* set_last holds values (after the first set) */
    const long long *set_src[N_KINDS];  /* index into the shared buffer of the kind */
    array_fn get_fn[N_KINDS];
    const unsigned int *get_vr[N_KINDS];
    long long get_n[N_KINDS];
    long long get_offset[N_KINDS];      /* where the outputs go in the shared buffer */
    double call_seconds;                /* time inside FMI calls, when profiling */
    /* Issue 14 (conversions on connections; added at the end, mirrored by stepper.py _Unit).
       Planned in cosim/system.py; NULL for a unit with nothing to convert, whose loop is the
       plain copy it always was. in_*: per Real input slot j, the value set is
       in_scale[j] * real[src[j]] + in_offset[j] (unit conversion, the connection's factor and
       offset, a contract port's conversion, composed). out_*: per Real output j of a contract
       port in other units, real[off + j] = out_scale[j] * real[off + j] + out_offset[j] right
       after fmi2GetReal, so that the buffer holds the contract's units. */
    const double *in_scale;
    const double *in_offset;
    const double *out_scale;
    const double *out_offset;
    /* -- FMI 3.0 units (issue 14, engineer A) -- */
    long long fmi_major;                /* 2 or 3: which form set_fn, get_fn, do_step have */
    long long get_values[N_KINDS];      /* FMI 3 nValues of each get (> get_n for arrays) */
    bool *set_bytes;                    /* FMI 3 Boolean inputs as fmi3Boolean (set_n[K_BOOL]) */
    bool *get_bytes;                    /* FMI 3 Boolean outputs as fmi3Boolean (get_values) */
} unit_t;

typedef struct {
    long long n_units;
    unit_t *units;
    double *real;
    int *ints;
    long long n_real;
    long long n_int;
    double *block; /* block_rows x (n_real + n_int) */
    long long block_rows;
    double t0;
    double h;
    long long profile;
    long long fail_unit;
    long long fail_call;
    long long fail_status;
    long long ended_unit; /* a unit that asked to end the run (Discard + fmi2Terminated) */
    const volatile int *stop; /* set by a signal handler: end the block after this step */
    long long stopped;        /* the block ended because *stop was set */
    /* Inputs fed from tables (scenario `inputs:`, cosim/tables.py). After step n, row n + 1
       of the samples goes to the table slots of the shared buffers: the units gather it in
       step n + 1, and the block row of step n (the values at t_{n+1}) shows it. Row 0 is put
       there before the first step (master.py). table_rows is 0 without tables. */
    const double *table_real;    /* table_rows x table_n_real */
    const int *table_int;        /* table_rows x table_n_int */
    long long table_rows;
    long long table_n_real;
    long long table_real_offset; /* first table slot in real[] */
    long long table_n_int;
    long long table_int_offset;  /* first table slot in ints[] */
} system_t;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* FMI 3 set of kind k: Booleans go through the unit's byte buffer (fmi3Boolean is one byte,
   the gathered values are int32); nothing is allocated. */
static int set3(unit_t *u, int k, long long cnt)
{
    void *values = u->set_buf[k];
    if (k == K_BOOL) {
        const int *src = (const int *)u->set_buf[k];
        for (long long j = 0; j < cnt; j++)
            u->set_bytes[j] = src[j] != 0;
        values = u->set_bytes;
    }
    return ((array3_fn)u->set_fn[k])(u->component, u->set_vr[k], (size_t)cnt, values, (size_t)cnt);
}

/* FMI 3 get of kind k: get_values[k] values (an array variable has several) into dst; Booleans
   through the byte buffer into the int32 buffer. */
static int get3(unit_t *u, int k, long long cnt, void *dst)
{
    const size_t n = (size_t)u->get_values[k];
    if (k != K_BOOL)
        return ((array3_fn)u->get_fn[k])(u->component, u->get_vr[k], (size_t)cnt, dst, n);
    int st = ((array3_fn)u->get_fn[k])(u->component, u->get_vr[k], (size_t)cnt, u->get_bytes, n);
    int *out = (int *)dst;
    for (size_t j = 0; j < n; j++)
        out[j] = u->get_bytes[j] != 0;
    return st;
}

/* fmi3DoStep of unit i at t. terminateSimulation (with OK, Warning or Discard) is the FMU's
   request to end the run, as FMI 2's Discard + fmi2Terminated: ended_unit. earlyReturn, which
   the unit was instantiated not to do (earlyReturnAllowed = false), sets *early: a fault.
   eventHandlingNeeded is ignored: without event mode the FMU handles its events inside doStep
   (docs/fmi3.md). */
static int do_step3(const system_t *s, const unit_t *u, double t, int *terminated, int *early)
{
    bool event = false, terminate = false, early_return = false;
    double last = t;
    int st = ((step3_fn)u->do_step)(u->component, t, s->h * (double)u->step_every, true, &event,
                                    &terminate, &early_return, &last);
    *terminated = st <= FMI2_DISCARD && terminate;
    *early = st <= FMI2_WARNING && early_return;
    return st;
}

#define FAIL(u, call, st)            \
    do {                             \
        s->fail_unit = (u);          \
        s->fail_call = (call);       \
        s->fail_status = (st);       \
        return r;                    \
    } while (0)

static long long run(system_t *s, long long n0, long long m, long long row0)
{
    const long long cols = s->n_real + s->n_int;
    double *real = s->real;
    int *ints = s->ints;
    long long r;
    for (r = 0; r < m; r++) {
        const long long n = n0 + r;
        const double t = s->t0 + (double)n * s->h;
        for (long long i = 0; i < s->n_units; i++) {
            unit_t *u = &s->units[i];
            if (u->step_every > 1 && n % u->step_every != 0)
                continue;
            double t_call = s->profile ? now() : 0.0;
            for (int k = 0; k < N_KINDS; k++) {
                const long long cnt = u->set_n[k];
                if (cnt == 0)
                    continue;
                const long long *src = u->set_src[k];
                if (k == K_REAL) {
                    double *buf = (double *)u->set_buf[k];
                    if (u->in_scale == NULL) {
                        for (long long j = 0; j < cnt; j++)
                            buf[j] = real[src[j]];
                    } else { /* a product and a sum, each rounded (no fma: -ffp-contract=off) */
                        const double *a = u->in_scale, *b = u->in_offset;
                        for (long long j = 0; j < cnt; j++)
                            buf[j] = a[j] * real[src[j]] + b[j];
                    }
                } else {
                    int *buf = (int *)u->set_buf[k];
                    for (long long j = 0; j < cnt; j++)
                        buf[j] = ints[src[j]];
                }
                /* An FMU keeps an input until it is set again: skip a set that changes nothing
                   (compared bit for bit, so a NaN is set once and then kept, too). */
                const size_t bytes = (size_t)cnt * (k == K_REAL ? sizeof(double) : sizeof(int));
                if (u->set_primed[k] && memcmp(u->set_last[k], u->set_buf[k], bytes) == 0)
                    continue;
                int st;
                if (u->fmi_major == 3)
                    st = set3(u, k, cnt);
                else
                    st = u->set_fn[k](u->component, u->set_vr[k], (size_t)cnt, u->set_buf[k]);
                if (st > FMI2_WARNING)
                    FAIL(i, CALL_SET + k, st);
                memcpy(u->set_last[k], u->set_buf[k], bytes);
                u->set_primed[k] = 1;
            }
            int st;
            if (u->fmi_major == 3) {
                int terminated = 0, early = 0;
                st = do_step3(s, u, t, &terminated, &early);
                if (st > FMI2_WARNING && !terminated)
                    FAIL(i, CALL_DO_STEP, st);
                if (early)
                    FAIL(i, CALL_EARLY_RETURN, st);
                if (terminated && s->ended_unit < 0)
                    s->ended_unit = i;
            } else if ((st = u->do_step(u->component, t, s->h * (double)u->step_every, 1)) > FMI2_WARNING) {
                /* fmi2Discard with fmi2Terminated set is the FMU's request to end the run:
                   finish this step for every unit, then stop. Anything else is a fault. */
                int terminated = 0;
                if (st != FMI2_DISCARD || u->bool_status == NULL ||
                    u->bool_status(u->component, FMI2_TERMINATED, &terminated) > FMI2_WARNING || !terminated)
                    FAIL(i, CALL_DO_STEP, st);
                if (s->ended_unit < 0)
                    s->ended_unit = i;
            }
            for (int k = 0; k < N_KINDS; k++) {
                const long long cnt = u->get_n[k];
                if (cnt == 0)
                    continue;
                void *dst = k == K_REAL ? (void *)(real + u->get_offset[k])
                                        : (void *)(ints + u->get_offset[k]);
                if (u->fmi_major == 3)
                    st = get3(u, k, cnt, dst);
                else
                    st = u->get_fn[k](u->component, u->get_vr[k], (size_t)cnt, dst);
                if (st > FMI2_WARNING)
                    FAIL(i, CALL_GET + k, st);
                if (k == K_REAL && u->out_scale != NULL) {
                    double *y = (double *)dst;
                    for (long long j = 0; j < cnt; j++)
                        y[j] = u->out_scale[j] * y[j] + u->out_offset[j];
                }
            }
            if (s->profile)
                u->call_seconds += now() - t_call;
        }
        if (s->table_rows > 0) { /* the table inputs from t_{n+1} on (run_block checked n + 1) */
            if (s->table_n_real > 0)
                memcpy(real + s->table_real_offset, s->table_real + (n + 1) * s->table_n_real,
                       (size_t)s->table_n_real * sizeof(double));
            if (s->table_n_int > 0)
                memcpy(ints + s->table_int_offset, s->table_int + (n + 1) * s->table_n_int,
                       (size_t)s->table_n_int * sizeof(int));
        }
        double *row = s->block + (row0 + r) * cols;
        memcpy(row, real, (size_t)s->n_real * sizeof(double));
        for (long long j = 0; j < s->n_int; j++)
            row[s->n_real + j] = (double)ints[j];
        if (s->ended_unit >= 0)
            return r + 1;
        if (s->stop != NULL && *s->stop) {
            s->stopped = 1;
            return r + 1;
        }
    }
    return r;
}

static PyObject *run_block(PyObject *self, PyObject *args)
{
    unsigned long long address;
    long long n0, m, row0 = 0;
    (void)self;
    if (!PyArg_ParseTuple(args, "KLL|L", &address, &n0, &m, &row0))
        return NULL;
    system_t *s = (system_t *)(uintptr_t)address;
    if (s == NULL || m < 0 || row0 < 0 || row0 + m > s->block_rows) {
        PyErr_SetString(PyExc_ValueError, "run_block: bad system or block length");
        return NULL;
    }
    if (s->table_rows > 0 && (n0 < 0 || n0 + m >= s->table_rows)) {
        PyErr_SetString(PyExc_ValueError, "run_block: steps beyond the input tables");
        return NULL;
    }
    s->fail_unit = -1;
    s->fail_call = -1;
    s->fail_status = 0;
    s->ended_unit = -1;
    s->stopped = 0;
    long long done = run(s, n0, m, row0);
    if (PyErr_Occurred()) /* an FMU's Python code left an error set: report it */
        return NULL;
    return PyLong_FromLongLong(done);
}

static PyMethodDef methods[] = {
    {"run_block", run_block, METH_VARARGS,
     "run_block(system_address, first_step, steps, row0=0) -> steps completed"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_stepper", "The master's inner loop in C.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__stepper(void) { return PyModule_Create(&module); }
