/* Two FMI 2.0 co-simulation FMUs in C, independent of the project, for the tests of cosim (built
   with -DRAMP or -DINTEGRATOR; their model descriptions are written by tests/test_cosim_library.py):
     Ramp:       output y (vr 0) = rate * t after each step, parameter rate (vr 1, default 1)
     Integrator: input u (vr 0), output x (vr 1): x(t + h) = x(t) + h u (u held over the step) */
#include <stdlib.h>
#include "fmi2Functions.h"

typedef struct { fmi2Real v[2]; fmi2Real time; } Model;

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean l, size_t n, const fmi2String cat[]) { return fmi2OK; }
static void start(Model *m) {
    m->v[0] = m->v[1] = m->time = 0.0;
#ifdef RAMP
    m->v[1] = 1.0;
#endif
}
fmi2Component fmi2Instantiate(fmi2String name, fmi2Type t, fmi2String guid, fmi2String res,
                              const fmi2CallbackFunctions *f, fmi2Boolean v, fmi2Boolean l) {
    Model *m = calloc(1, sizeof(Model));
    if (m) start(m);
    return m;
}
void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd,
                               fmi2Real t1) {
    ((Model *)c)->time = t0;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
#ifdef RAMP
    Model *m = (Model *)c;
    m->v[0] = m->v[1] * m->time;
#endif
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) {
    start((Model *)c);
    return fmi2OK;
}
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1) return fmi2Error;
        v[k] = ((Model *)c)->v[vr[k]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1) return fmi2Error;
        ((Model *)c)->v[vr[k]] = v[k];
    }
    return fmi2OK;
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean x) {
    Model *m = (Model *)c;
#ifdef RAMP
    m->v[0] = m->v[1] * (t + h);
#else
    m->v[1] += h * m->v[0];
#endif
    m->time = t + h;
    return fmi2OK;
}
#define NONE(name, ...) fmi2Status name(fmi2Component c, __VA_ARGS__) { return fmi2Error; }
NONE(fmi2GetInteger, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
NONE(fmi2SetInteger, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
NONE(fmi2GetBoolean, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
NONE(fmi2SetBoolean, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
NONE(fmi2GetString, const fmi2ValueReference vr[], size_t n, fmi2String v[])
NONE(fmi2SetString, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
NONE(fmi2GetFMUstate, fmi2FMUstate *s)
NONE(fmi2SetFMUstate, fmi2FMUstate s)
NONE(fmi2FreeFMUstate, fmi2FMUstate *s)
NONE(fmi2SerializedFMUstateSize, fmi2FMUstate s, size_t *n)
NONE(fmi2SerializeFMUstate, fmi2FMUstate s, fmi2Byte b[], size_t n)
NONE(fmi2DeSerializeFMUstate, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
NONE(fmi2GetDirectionalDerivative, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference k[], size_t nk,
     const fmi2Real dk[], fmi2Real du[])
NONE(fmi2SetRealInputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[])
NONE(fmi2GetRealOutputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[])
fmi2Status fmi2CancelStep(fmi2Component c) { return fmi2Error; }
NONE(fmi2GetStatus, const fmi2StatusKind s, fmi2Status *v)
NONE(fmi2GetRealStatus, const fmi2StatusKind s, fmi2Real *v)
NONE(fmi2GetIntegerStatus, const fmi2StatusKind s, fmi2Integer *v)
NONE(fmi2GetBooleanStatus, const fmi2StatusKind s, fmi2Boolean *v)
NONE(fmi2GetStringStatus, const fmi2StatusKind s, fmi2String *v)
