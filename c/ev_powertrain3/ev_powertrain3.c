/* CEvPowertrain3: the EV drive motor of c/ev_powertrain as an FMI 3.0 co-simulation FMU, written
 * in C against the FMI 3 headers fmpy ships, with its ports named and scaled as a supplier might
 * ship them instead of as the bench's powertrain contract has them (docs/fmi3.md):
 *
 *   contract            this FMU            unit here   declared (modelDescription.xml)
 *   accel_pedal [1]     throttle            %           BaseUnit factor 0.01
 *   brake_pedal [1]     brake               %           BaseUnit factor 0.01
 *   shaft_speed [rad/s] engine_speed        rpm         BaseUnit rad=1 s=-1 factor pi/30
 *   shaft_torque [N.m]  output_torque       kN.m        BaseUnit kg=1 m=2 s=-2 factor 1000
 *
 * Inside, everything is SI and the equations are those of c/ev_powertrain/ev_powertrain.c in the
 * same order (the step function below is that one with the port conversions around it):
 *   T_dem = a min(T_max, P_max/|w|) - b T_regen(w),  T = lag(T_dem) (exact first order),
 *   electrical power T w / eta (motoring) or T w eta (regenerating), integrated per step.
 * A port converts by its unit's BaseUnit, SI = factor * value (offsets are 0), with the factor
 * written as in the XML. Parameters and the other outputs keep c/ev_powertrain's names and SI
 * units. Co-simulation only, no event mode, fixed step (the first doStep fixes it).
 */
#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

/* Value references (unique over all types, as FMI 3 requires); time is 0. */
enum {
    TIME, TORQUE_MAX, POWER_MAX, REGEN_TORQUE_MAX, REGEN_POWER_MAX, REGEN_FADE_SPEED,
    TIME_CONSTANT, EFFICIENCY, THROTTLE, BRAKE, ENGINE_SPEED, OUTPUT_TORQUE, TORQUE_DEMAND,
    POWER_ELECTRIC, ENERGY_DRIVE, ENERGY_REGEN, N_FLOAT64
};
enum { REGEN = N_FLOAT64, N_VR };

/* The BaseUnit factors of modelDescription.xml: SI value = factor * port value. */
static const double PERCENT = 0.01;                /* % -> 1 */
static const double RPM = 0.10471975511965977;     /* rpm -> rad/s (pi / 30) */
static const double KILO = 1000.0;                 /* kN.m -> N.m */

typedef struct {
    double r[N_FLOAT64];
    bool regen;
    double torque;  /* the lag's state, shaft torque in N.m (output_torque is it in kN.m) */
    double time, dt, lag_a;
    int started;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} Instance;

static const char *TOKEN = "{3f0c9a2e-6d41-4b7a-9e15-c8a2d0b7e643}";

static void log_error(Instance *m, const char *msg) {
    if (m->log) m->log(m->env, fmi3Error, "logStatusError", msg);
}

static double available_torque(const double *r, double w) {
    return w * r[TORQUE_MAX] <= r[POWER_MAX] ? r[TORQUE_MAX] : r[POWER_MAX] / w;
}

static double regen_torque(const Instance *m, double w) {
    const double *r = m->r;
    double t;
    if (!m->regen) return 0.0;
    t = w * r[REGEN_TORQUE_MAX] <= r[REGEN_POWER_MAX] ? r[REGEN_TORQUE_MAX] : r[REGEN_POWER_MAX] / w;
    return w < r[REGEN_FADE_SPEED] ? t * w / r[REGEN_FADE_SPEED] : t;
}

static double clip01(double x) { return x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x; }

static void step(Instance *m) {
    double *r = m->r;
    /* the ports in SI: pedals 0..1, speed in rad/s */
    double a = clip01(PERCENT * r[THROTTLE]), b = clip01(PERCENT * r[BRAKE]);
    double w = RPM * r[ENGINE_SPEED];
    double aw = fabs(w);
    double demand = a * available_torque(r, aw) - b * regen_torque(m, aw);
    double t, p_mech;
    r[TORQUE_DEMAND] = demand;
    t = m->lag_a * m->torque + (1.0 - m->lag_a) * demand;
    m->torque = t;
    r[OUTPUT_TORQUE] = t / KILO;
    p_mech = t * w;
    if (p_mech >= 0.0) {
        r[POWER_ELECTRIC] = p_mech / r[EFFICIENCY];
        r[ENERGY_DRIVE] += r[POWER_ELECTRIC] * m->dt;
    } else {
        r[POWER_ELECTRIC] = p_mech * r[EFFICIENCY];
        r[ENERGY_REGEN] -= r[POWER_ELECTRIC] * m->dt;
    }
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cat[]) {
    (void)c; (void)on; (void)n; (void)cat; return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String name, fmi3String token, fmi3String resources, fmi3Boolean visible,
    fmi3Boolean logging, fmi3Boolean event_mode, fmi3Boolean early_return,
    const fmi3ValueReference required[], size_t n_required, fmi3InstanceEnvironment env,
    fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback intermediate) {
    Instance *m;
    (void)name; (void)resources; (void)visible; (void)logging; (void)early_return;
    (void)required; (void)n_required; (void)intermediate;
    if (!token || strcmp(token, TOKEN) != 0) {
        if (log) log(env, fmi3Error, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    if (event_mode) {
        if (log) log(env, fmi3Error, "logStatusError", "event mode is not supported");
        return NULL;
    }
    m = (Instance *)calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->r[TORQUE_MAX] = 300.0; m->r[POWER_MAX] = 100e3;
    m->r[REGEN_TORQUE_MAX] = 150.0; m->r[REGEN_POWER_MAX] = 60e3; m->r[REGEN_FADE_SPEED] = 20.0;
    m->r[TIME_CONSTANT] = 0.01; m->r[EFFICIENCY] = 0.92;
    m->regen = true;
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol,
                                       fmi3Float64 start, fmi3Boolean stop_defined,
                                       fmi3Float64 stop) {
    Instance *m = (Instance *)c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    m->time = start;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }

#define CHECK_VR(ok) do { if (!(ok)) { log_error(m, "unknown value reference"); return fmi3Error; } } while (0)
#define CHECK_SCALARS() do { if (nv != n) { log_error(m, "every variable is a scalar: nValues must equal nValueReferences"); return fmi3Error; } } while (0)

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Float64 v[], size_t nv) {
    Instance *m = (Instance *)c; size_t i;
    CHECK_SCALARS();
    for (i = 0; i < n; i++) {
        CHECK_VR(vr[i] < N_FLOAT64);
        v[i] = vr[i] == TIME ? m->time : m->r[vr[i]];
    }
    return fmi3OK;
}
fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Float64 v[], size_t nv) {
    Instance *m = (Instance *)c; size_t i;
    CHECK_SCALARS();
    for (i = 0; i < n; i++) {
        CHECK_VR(vr[i] < N_FLOAT64);
        if (vr[i] == TIME || vr[i] >= OUTPUT_TORQUE) { log_error(m, "time and outputs cannot be set"); return fmi3Error; }
        if (m->started && vr[i] < THROTTLE) { log_error(m, "parameters are fixed"); return fmi3Error; }
        m->r[vr[i]] = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          fmi3Boolean v[], size_t nv) {
    Instance *m = (Instance *)c; size_t i;
    CHECK_SCALARS();
    for (i = 0; i < n; i++) { CHECK_VR(vr[i] == REGEN); v[i] = m->regen; }
    return fmi3OK;
}
fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                          const fmi3Boolean v[], size_t nv) {
    Instance *m = (Instance *)c; size_t i;
    CHECK_SCALARS();
    for (i = 0; i < n; i++) {
        CHECK_VR(vr[i] == REGEN);
        if (m->started) { log_error(m, "parameters are fixed"); return fmi3Error; }
        m->regen = v[i];
    }
    return fmi3OK;
}
fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        fmi3Int32 v[], size_t nv) {
    (void)c; (void)vr; (void)v; (void)nv; return n ? fmi3Error : fmi3OK;
}
fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                        const fmi3Int32 v[], size_t nv) {
    (void)c; (void)vr; (void)v; (void)nv; return n ? fmi3Error : fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_prior,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) {
    Instance *m = (Instance *)c;
    (void)no_prior;
    *event = false; *terminate = false; *early = false; *last = t;
    if (!m->started) {
        if (!(h > 0.0)) { log_error(m, "step size must be > 0"); return fmi3Error; }
        m->dt = h;
        m->lag_a = m->r[TIME_CONSTANT] > 0.0 ? exp(-h / m->r[TIME_CONSTANT]) : 0.0;
        m->started = 1;
    } else if (fabs(h - m->dt) > 1e-9 * m->dt) {
        log_error(m, "fixed-step model: the step size changed");
        return fmi3Error;
    }
    step(m);
    m->time = t + h;
    *last = m->time;
    return fmi3OK;
}

#include "fmi3_stubs.h" /* c/fmi3_stubs.h: the functions this FMU does not support */
