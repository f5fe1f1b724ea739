/* The FMI plumbing both interfaces share (native_fmi2.c, native_fmi3.c include it once each): the states,
   checks and messages of fmu_common/slave.py (FmuSlave) over the model's tables and traced functions
   (native_model.h), FMU state and its serialisation.  Written once, so the FMI 2.0 and FMI 3.0 FMUs of a
   model behave alike; only the calls' names (FMI_PREFIX) and the C types of the values differ.

   The includer defines before including: FMI_PREFIX ("fmi2" or "fmi3"); the type Callbacks; and declares
     static void emit(const Callbacks *cb, const char *instance, int status, const char *category, const char *message);
     static int locate(int type, unsigned vr, Slot *slot);     where a value reference of a type lives (0: nowhere)
     static void known_references(RtText *t, int type);        "; the Real value references of M are 0..N"
     static int ctype_of(int type);                              AS_*: the C type of that type's value arrays
   (a type: the interface's own numbering of its get and set calls; 0 is its floating-point type). */
#ifndef NATIVE_PLUMBING_H
#define NATIVE_PLUMBING_H

#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "native_model.h"
#include "native_rt.h"

/* fmi2Status and fmi3Status number their values alike */
enum { S_OK = 0, S_WARNING = 1, S_DISCARD = 2, S_ERROR = 3 };
enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED, ERROR };
static const char *const MODE_NAMES[] = {"instantiated", "initialization mode", "step mode", "terminated", "error"};
#define MAGIC 0x4e415456u
#define STATE_MAGIC 0x4e415453u

/* the C type of a get or set call's values */
enum { AS_DOUBLE, AS_INT, AS_INT64, AS_BOOL };

/* where a value lives: area 'R', 'I', 'B' (the model's values) or 'T' (the time); v: its declaration */
typedef struct {
    char area;
    unsigned index;
    const NativeVariable *v;
} Slot;

typedef struct {
    NativeInstance m;        /* first: the generated code sees only this */
    unsigned magic;
    char *name;
    char *resources;         /* the resource location (start_values.json), or NULL */
    Callbacks cb;
    int logging_on, n_categories;
    char **categories;
    int mode, settable_mode; /* settable_mode: the mode at the last _update_settable */
    int worst;               /* worst status logged in this call */
    int n_problems, problem_capacity;  /* native_problem collects here during a parameter check */
    char **problem_text;
    int *problem_error;
} Instance;

typedef struct {
    unsigned magic;
    int mode, settable_mode;
    double time;
    double *r, *s;
    int *i, *b;
} State;

static void emit(const Callbacks *cb, const char *instance, int status, const char *category, const char *message);
static int locate(int type, unsigned vr, Slot *slot);
static void known_references(RtText *t, int type);
static int ctype_of(int type);

/* ---- logging --------------------------------------------------------------------------- */

static int wanted(const Instance *c, int status, const char *category) {
    int k;
    if (status != S_OK) return 1;
    if (!c->logging_on) return 0;
    if (c->n_categories == 0) return 1;
    for (k = 0; k < c->n_categories; k++)
        if (strcmp(category, c->categories[k]) == 0) return 1;
    return 0;
}

static void log_message(Instance *c, int status, const char *message) {
    const char *category = status == S_ERROR ? "logStatusError" : status == S_WARNING ? "logStatusWarning" : "logAll";
    if (status > c->worst) c->worst = status;
    if (wanted(c, status, category)) emit(&c->cb, c->name, status, category, message);
}

/* FmuSlave.fail: log, enter the error state */
static int fail(Instance *c, const char *message) {
    log_message(c, S_ERROR, message);
    c->mode = ERROR;
    return S_ERROR;
}

void native_fail(NativeInstance *m, const char *message) { fail((Instance *)m, message); }
void native_log(NativeInstance *m, int status, const char *message) { log_message((Instance *)m, status, message); }

void native_problem(NativeInstance *m, int is_error, const char *message) {
    Instance *c = (Instance *)m;
    if (c->n_problems == c->problem_capacity) {
        int n = c->problem_capacity ? 2 * c->problem_capacity : 16;
        char **text = realloc(c->problem_text, (size_t)n * sizeof *text);
        int *error;
        if (text == NULL) return;
        c->problem_text = text;
        error = realloc(c->problem_error, (size_t)n * sizeof *error);
        if (error == NULL) return;
        c->problem_error = error;
        c->problem_capacity = n;
    }
    c->problem_text[c->n_problems] = malloc(strlen(message) + 1);
    if (c->problem_text[c->n_problems] == NULL) return;
    strcpy(c->problem_text[c->n_problems], message);
    c->problem_error[c->n_problems++] = is_error;
}

static void clear_problems(Instance *c) {
    int k;
    for (k = 0; k < c->n_problems; k++) free(c->problem_text[k]);
    c->n_problems = 0;
}

/* the status of a call: error or warning if one was logged (as the Python FMUs' shim) */
static int finish(Instance *c, int status) {
    if (c->worst == S_WARNING && status == S_OK) status = S_WARNING;
    if (c->worst >= S_ERROR && status < S_ERROR) status = S_ERROR;
    c->worst = S_OK;
    return status;
}

/* ---- the checks of fmi_entry and _require_mode ------------------------------------------- */

/* The live instances: a handle is dereferenced only if it is one (a freed or foreign pointer is
   refused, never read). */
typedef struct Live {
    Instance *c;
    struct Live *next;
} Live;
static Live *live = NULL;
static char live_lock = 0;

static void lock(void) {
    while (__atomic_test_and_set(&live_lock, __ATOMIC_ACQUIRE)) {
    }
}
static void unlock(void) { __atomic_clear(&live_lock, __ATOMIC_RELEASE); }

static int track(Instance *c) {
    Live *entry = malloc(sizeof *entry);
    if (entry == NULL) return 0;
    lock();
    entry->c = c;
    entry->next = live;
    live = entry;
    unlock();
    return 1;
}

/* remove: also forget it */
static Instance *find(const void *component, int remove) {
    Live **p, *found;
    Instance *c = NULL;
    lock();
    for (p = &live; *p != NULL; p = &(*p)->next)
        if ((const void *)(*p)->c == component) break;
    if (*p != NULL) {
        c = (*p)->c;
        if (remove) {
            found = *p;
            *p = found->next;
            free(found);
        }
    }
    unlock();
    return c;
}

static Instance *begin(const void *component) {
    Instance *c = component == NULL ? NULL : find(component, 0);
    if (c == NULL || c->magic != MAGIC) return NULL;
    c->worst = S_OK;
    return c;
}

static int in_error(Instance *c, const char *call) {
    char text[512];
    if (c->mode != ERROR) return 0;
    snprintf(text, sizeof text, "%s is not allowed: the instance is in the error state; only " FMI_PREFIX "Reset and "
             FMI_PREFIX "FreeInstance are allowed", call);
    fail(c, text);
    return 1;
}

static int require_mode(Instance *c, const char *call, int n, const int *modes) {
    char text[512];
    size_t used;
    int k;
    for (k = 0; k < n; k++)
        if (c->mode == modes[k]) return 1;
    used = (size_t)snprintf(text, sizeof text, "%s is not allowed in the %s state (allowed in: ", call, MODE_NAMES[c->mode]);
    for (k = 0; k < n && used < sizeof text; k++)
        used += (size_t)snprintf(text + used, sizeof text - used, "%s%s", k ? ", " : "", MODE_NAMES[modes[k]]);
    if (used < sizeof text) snprintf(text + used, sizeof text - used, ")");
    fail(c, text);
    return 0;
}

/* a generated function's result: a Python exception becomes FmuSlave._guarded's message */
static int model_result(Instance *c, const char *call, int code) {
    RtText text;
    if (code == 0) return 1;
    if (code > 0 || code == -2) {    /* -2: the model's own exception, its repr in c->m.raised */
        rt_text_init(&text);
        rt_text_str(&text, call);
        rt_text_str(&text, " failed: ");
        rt_text_str(&text, code > 0 ? native_exceptions[code] : c->m.raised.text);
        fail(c, text.text);
    }
    return 0;
}

/* a call this FMU does not provide: logged, and the error state (as FmuSlave's unsupported calls) */
static int unsupported(const void *component, const char *message) {
    Instance *c = begin(component);
    if (c == NULL) return S_ERROR;
    return finish(c, fail(c, message));
}

/* ---- parameters: FmuSlave.parameter_problems --------------------------------------------- */

static int in_interval(double x, int low_set, double low, int low_open, int high_set, double high, int high_open) {
    if (!isfinite(x)) return 0;
    if (low_set && (x < low || (low_open && x == low))) return 0;
    if (high_set && (x > high || (high_open && x == high))) return 0;
    return 1;
}

static void value_text(RtText *t, const NativeVariable *v, const Instance *c) {
    char number[32];
    if (v->type == 'R') {
        rt_text_repr(t, c->m.r[v->vr]);
    } else if (v->type == 'I') {
        snprintf(number, sizeof number, "%d", c->m.i[v->vr]);
        rt_text_str(t, number);
    } else {
        rt_text_str(t, c->m.b[v->vr] ? "True" : "False");
    }
}

/* FmuSlave.parameter_problems into c->problem_*; the result of extra_parameter_problems (0, or what
   it raised: then the problems are dropped, as Python's list is) */
static int parameter_problems(Instance *c) {
    int code;
    unsigned k;
    clear_problems(c);
    for (k = 0; k < native_model.n_variables; k++) {
        const NativeVariable *v = &native_model.variables[k];
        double x;
        RtText t;
        if (v->causality != 'p') continue;
        x = v->type == 'R' ? c->m.r[v->vr] : v->type == 'I' ? (double)c->m.i[v->vr] : (double)c->m.b[v->vr];
        rt_text_init(&t);
        if (v->n_items > 0) {
            if (!(1 <= x && x <= v->n_items)) {
                rt_text_str(&t, "parameter "); rt_text_str(&t, v->name); rt_text_str(&t, " = ");
                value_text(&t, v, c);
                rt_text_str(&t, " is invalid; allowed values: "); rt_text_str(&t, v->items_text);
                native_problem(&c->m, 1, t.text);
            }
        } else if (v->has_valid && !in_interval(x, v->valid_low_set, v->valid_low, v->valid_low_open,
                                                v->valid_high_set, v->valid_high, v->valid_high_open)) {
            rt_text_str(&t, "parameter "); rt_text_str(&t, v->name); rt_text_str(&t, " = ");
            value_text(&t, v, c);
            rt_text_str(&t, " is out of range; it must lie in "); rt_text_str(&t, v->valid_text);
            native_problem(&c->m, 1, t.text);
        } else if (v->type == 'R' && !isfinite(x)) {    /* no range declared: any number */
            rt_text_str(&t, "parameter "); rt_text_str(&t, v->name); rt_text_str(&t, " = ");
            value_text(&t, v, c);
            rt_text_str(&t, " is not a finite number");
            native_problem(&c->m, 1, t.text);
        } else if (v->has_recommended && !in_interval(x, v->rec_low_set, v->rec_low, v->rec_low_open,
                                                      v->rec_high_set, v->rec_high, v->rec_high_open)) {
            rt_text_str(&t, "parameter "); rt_text_str(&t, v->name); rt_text_str(&t, " = ");
            value_text(&t, v, c);
            rt_text_str(&t, " is outside the recommended range "); rt_text_str(&t, v->recommended_text);
            rt_text_str(&t, "; running anyway");
            native_problem(&c->m, 0, t.text);
        }
    }
    code = native_model.extra_problems(&c->m);
    if (code != 0) clear_problems(c);
    return code;
}

static int any_parameter_error(Instance *c, const char *call) {
    int k, found = 0;
    if (!model_result(c, call, parameter_problems(c))) return 1;
    for (k = 0; k < c->n_problems; k++) found |= c->problem_error[k];
    clear_problems(c);
    return found;
}

/* ---- instances ------------------------------------------------------------------------- */

static void start_values(Instance *c) {
    RtText error;
    memcpy(c->m.r, native_model.real_start, native_model.n_real * sizeof(double));
    memcpy(c->m.i, native_model.integer_start, native_model.n_integer * sizeof(int));
    memcpy(c->m.b, native_model.boolean_start, native_model.n_boolean * sizeof(int));
    memcpy(c->m.s, native_model.state_start, native_model.n_state * sizeof(double));
    c->m.time = 0.0;
    c->m.parameter_path = -1;
    c->mode = c->settable_mode = INSTANTIATED;
    /* the Python FMU's reset makes a new instance, which reads the file again */
    if (rt_start_values(&c->m, &native_model, c->resources, &error)) {
        log_message(c, S_ERROR, error.text);   /* and unusable: every later call names the state */
        c->mode = ERROR;
    }
}

static void free_instance(Instance *c) {
    int k;
    if (c == NULL) return;
    clear_problems(c);
    free(c->problem_text);
    free(c->problem_error);
    for (k = 0; k < c->n_categories; k++) free(c->categories[k]);
    free(c->categories);
    free(c->m.r);
    free(c->m.i);
    free(c->m.b);
    free(c->m.s);
    free(c->m.kept);
    free(c->name);
    free(c->resources);
    c->magic = 0;
    free(c);
}

/* a new live instance with the start values and those of the resources' start_values.json (the
   arguments checked by the caller; ``resources`` may be NULL), or NULL */
static Instance *new_instance(const char *name, const char *resources, const Callbacks *cb, int logging_on) {
    Instance *c = calloc(1, sizeof *c);
    if (c == NULL) return NULL;
    c->magic = MAGIC;
    c->cb = *cb;
    c->logging_on = logging_on;
    c->name = malloc(strlen(name) + 1);
    c->m.r = calloc(native_model.n_real + 1, sizeof(double));
    c->m.i = calloc(native_model.n_integer + 1, sizeof(int));
    c->m.b = calloc(native_model.n_boolean + 1, sizeof(int));
    c->m.s = calloc(native_model.n_state + 1, sizeof(double));
    c->m.kept = calloc(native_model.n_kept + 1, sizeof(double));
    if (c->name == NULL || c->m.r == NULL || c->m.i == NULL || c->m.b == NULL || c->m.s == NULL || c->m.kept == NULL) {
        free_instance(c);
        return NULL;
    }
    strcpy(c->name, name);
    if (resources != NULL) {
        c->resources = malloc(strlen(resources) + 1);
        if (c->resources == NULL) {
            free_instance(c);
            return NULL;
        }
        strcpy(c->resources, resources);
    }
    start_values(c);
    if (!track(c)) {
        free_instance(c);
        return NULL;
    }
    return c;
}

static void forget_instance(const void *component) {
    Instance *c = component == NULL ? NULL : find(component, 1);
    free_instance(c);   /* NULL (not an instance of this FMU, or freed already): nothing */
}

static int set_debug_logging(const void *component, int logging_on, size_t n, const char *const categories[]) {
    Instance *c = begin(component);
    size_t k;
    if (c == NULL) return S_ERROR;
    for (k = 0; k < (size_t)c->n_categories; k++) free(c->categories[k]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
    c->logging_on = logging_on;
    if (n > 0 && categories != NULL) {
        c->categories = calloc(n, sizeof *c->categories);
        if (c->categories == NULL) return S_ERROR;
        for (k = 0; k < n; k++) {
            const char *name = categories[k] ? categories[k] : "";
            c->categories[k] = malloc(strlen(name) + 1);
            if (c->categories[k] == NULL) return S_ERROR;
            strcpy(c->categories[k], name);
            c->n_categories++;
        }
    }
    return S_OK;
}

/* ---- the mode changes ------------------------------------------------------------------ */

/* FMI 2: fmi2SetupExperiment (time) and fmi2EnterInitializationMode (no time); FMI 3: both in one */
static int start_time(Instance *c, const char *call, double time) {
    static const int modes[] = {INSTANTIATED};
    if (in_error(c, call) || !require_mode(c, call, 1, modes)) return 0;
    c->m.time = time;
    return 1;
}

static int enter_initialization(Instance *c, const char *call) {
    static const int modes[] = {INSTANTIATED};
    if (in_error(c, call) || !require_mode(c, call, 1, modes)) return finish(c, S_ERROR);
    c->mode = c->settable_mode = INITIALIZATION;
    return finish(c, S_OK);
}

static int exit_initialization(const void *component, const char *call) {
    static const int modes[] = {INITIALIZATION};
    Instance *c = begin(component);
    int k, errors = 0, last = -1;
    if (c == NULL) return S_ERROR;
    if (in_error(c, call) || !require_mode(c, call, 1, modes)) return finish(c, S_ERROR);
    if (!model_result(c, call, parameter_problems(c))) return finish(c, S_ERROR);
    for (k = 0; k < c->n_problems; k++) {
        if (!c->problem_error[k]) log_message(c, S_WARNING, c->problem_text[k]);
        else {
            errors++;
            last = k;
        }
    }
    if (errors) {
        for (k = 0; k < c->n_problems; k++)
            if (c->problem_error[k] && k != last) log_message(c, S_ERROR, c->problem_text[k]);
        fail(c, c->problem_text[last]);
        clear_problems(c);
        return finish(c, S_ERROR);
    }
    clear_problems(c);
    if (!model_result(c, call, native_model.init(&c->m))) return finish(c, S_ERROR);
    c->mode = c->settable_mode = STEP;
    return finish(c, S_OK);
}

static int terminate(const void *component, const char *call) {
    static const int modes[] = {STEP, INITIALIZATION};
    Instance *c = begin(component);
    if (c == NULL) return S_ERROR;
    if (in_error(c, call) || !require_mode(c, call, 2, modes)) return finish(c, S_ERROR);
    c->mode = TERMINATED;
    return finish(c, S_OK);
}

static int reset(const void *component) {
    Instance *c = begin(component);
    if (c == NULL) return S_ERROR;
    start_values(c);
    c->worst = S_OK;   /* OK even if start_values.json cannot be used (logged; the Python FMU's status) */
    return S_OK;
}

/* FmuSlave.do_step: the step from t to t + h, the inputs checked */
static int do_step(Instance *c, const char *call, double t, double h) {
    static const int modes[] = {STEP};
    RtText text;
    unsigned k;
    if (in_error(c, call)) return finish(c, S_ERROR);
    if (c->mode != STEP && !require_mode(c, call, 1, modes)) return finish(c, S_ERROR);
    rt_text_init(&text);
    if (!(h > 0.0 && isfinite(h))) {
        rt_text_str(&text, call); rt_text_str(&text, ": communicationStepSize = "); rt_text_repr(&text, h);
        rt_text_str(&text, " is invalid; it must be a finite number > 0");
        return finish(c, fail(c, text.text));
    }
    if (!isfinite(t)) {
        rt_text_str(&text, call); rt_text_str(&text, ": currentCommunicationPoint = "); rt_text_repr(&text, t);
        rt_text_str(&text, " is not finite");
        return finish(c, fail(c, text.text));
    }
    for (k = 0; k < native_model.n_variables; k++) {    /* FmuSlave.check_inputs */
        const NativeVariable *v = &native_model.variables[k];
        if (v->causality == 'i' && v->type == 'R' && !isfinite(c->m.r[v->vr])) {
            rt_text_str(&text, call); rt_text_str(&text, " at t = "); rt_text_repr(&text, t);
            rt_text_str(&text, ": input "); rt_text_str(&text, v->name); rt_text_str(&text, " = ");
            rt_text_repr(&text, c->m.r[v->vr]);
            rt_text_str(&text, " is not finite; inputs must be finite numbers");
            return finish(c, fail(c, text.text));
        }
    }
    if (!model_result(c, call, native_model.step(&c->m, t, h))) return finish(c, S_ERROR);
    c->m.time = t + h;
    return finish(c, S_OK);
}

/* ---- get and set ----------------------------------------------------------------------- */

static unsigned count_of(char area) {
    return area == 'R' ? native_model.n_real : area == 'I' ? native_model.n_integer : native_model.n_boolean;
}

/* the declaration of the value `vr` of area 'R', 'I' or 'B' */
static const NativeVariable *variable_of(char area, unsigned vr) {
    unsigned k;
    for (k = 0; k < native_model.n_variables; k++)
        if (native_model.variables[k].vr == vr && native_model.variables[k].type == area)
            return &native_model.variables[k];
    return NULL;
}

static int unknown_in_list(Instance *c, const char *call, int type, const unsigned vr[], size_t nvr) {
    RtText t;
    char number[64];
    size_t k;
    rt_text_init(&t);
    rt_text_str(&t, call);
    rt_text_str(&t, ": unknown value reference in [");
    for (k = 0; k < nvr; k++) {
        snprintf(number, sizeof number, "%s%u", k ? ", " : "", vr[k]);
        rt_text_str(&t, number);
    }
    rt_text_str(&t, "]");
    known_references(&t, type);
    return fail(c, t.text);
}

static void put_value(void *values, int ctype, size_t k, double x, long long n) {
    switch (ctype) {
    case AS_DOUBLE: ((double *)values)[k] = x; break;
    case AS_INT: ((int *)values)[k] = (int)n; break;
    case AS_INT64: ((int64_t *)values)[k] = (int64_t)n; break;
    default: ((_Bool *)values)[k] = n != 0; break;
    }
}

/* FmuSlave._get; values as the Python FMU returns them on failure (NaN, 0, false) */
static int get_values(const void *component, const char *call, int type, const unsigned vr[], size_t nvr,
                      void *values) {
    Instance *c = begin(component);
    int ctype;
    Slot slot;
    size_t k;
    if (c == NULL) return S_ERROR;
    ctype = ctype_of(type);
    if (nvr > 0 && (vr == NULL || values == NULL)) return finish(c, fail(c, "a NULL array"));
    if (ctype == AS_DOUBLE && c->mode == INITIALIZATION && !any_parameter_error(c, call))   /* _refresh_initial_outputs */
        model_result(c, call, native_model.init(&c->m));
    for (k = 0; k < nvr; k++)
        if (!locate(type, vr[k], &slot)) break;
    if (k < nvr || c->worst >= S_ERROR) {
        if (k < nvr) unknown_in_list(c, call, type, vr, nvr);
        for (k = 0; k < nvr; k++) put_value(values, ctype, k, NAN, 0);
        return finish(c, S_ERROR);
    }
    for (k = 0; k < nvr; k++) {
        locate(type, vr[k], &slot);
        if (slot.area == 'R') put_value(values, ctype, k, c->m.r[slot.index], 0);
        else if (slot.area == 'T') put_value(values, ctype, k, c->m.time, 0);
        else if (slot.area == 'I') put_value(values, ctype, k, 0.0, c->m.i[slot.index]);
        else put_value(values, ctype, k, 0.0, c->m.b[slot.index] != 0);
    }
    return finish(c, S_OK);
}

static int settable(const Instance *c, const NativeVariable *v) {
    if (v->causality == 'i') return c->settable_mode == INSTANTIATED || c->settable_mode == INITIALIZATION ||
                                    c->settable_mode == STEP;
    if (v->causality == 'p') return c->settable_mode == INSTANTIATED || c->settable_mode == INITIALIZATION;
    return 0;
}

/* FmuSlave._set: in order, up to the first reference that cannot be set */
static int set_values(const void *component, const char *call, int type, const unsigned vr[], size_t nvr,
                      const void *values) {
    Instance *c = begin(component);
    char text[1024];
    int ctype;
    size_t k;
    if (c == NULL) return S_ERROR;
    ctype = ctype_of(type);
    if (in_error(c, call)) return finish(c, S_ERROR);
    if (nvr > 0 && (vr == NULL || values == NULL)) return finish(c, fail(c, "a NULL array"));
    for (k = 0; k < nvr; k++) {
        Slot slot;
        long long n = 0;
        if (!locate(type, vr[k], &slot)) {
            RtText t;
            rt_text_init(&t);
            snprintf(text, sizeof text, "%s: unknown value reference %u", call, vr[k]);
            rt_text_str(&t, text);
            known_references(&t, type);
            return finish(c, fail(c, t.text));
        }
        if (slot.area == 'T') {   /* FMI 3.0: the independent variable is never set */
            snprintf(text, sizeof text, "%s: cannot set time in the %s state: the independent variable cannot be set",
                     call, MODE_NAMES[c->mode]);
            return finish(c, fail(c, text));
        }
        if (!settable(c, slot.v)) {
            char why[128];
            const NativeVariable *v = slot.v;
            if (v->causality == 'p') snprintf(why, sizeof why, "fixed parameters can only be set before "
                                              FMI_PREFIX "ExitInitializationMode");
            else if (v->causality == 'o') snprintf(why, sizeof why, "outputs cannot be set");
            else snprintf(why, sizeof why, "nothing can be set in the %s state", MODE_NAMES[c->mode]);
            snprintf(text, sizeof text, "%s: cannot set %s in the %s state: %s", call, v->name, MODE_NAMES[c->mode], why);
            return finish(c, fail(c, text));
        }
        if (ctype == AS_INT) n = ((const int *)values)[k];
        else if (ctype == AS_INT64) n = ((const int64_t *)values)[k];
        else if (ctype == AS_BOOL) n = ((const _Bool *)values)[k];
        if (slot.area == 'I' && (n < INT_MIN || n > INT_MAX)) {  /* an Int64 (an enumeration) beyond int */
            snprintf(text, sizeof text, "%s: %s = %lld is out of the range of a 32-bit integer", call, slot.v->name, n);
            return finish(c, fail(c, text));
        }
        if (slot.area == 'R') c->m.r[slot.index] = ((const double *)values)[k];
        else if (slot.area == 'I') c->m.i[slot.index] = (int)n;
        else c->m.b[slot.index] = n != 0;
    }
    return finish(c, S_OK);
}

/* a get or set of a type this FMU has no variables of: an error unless no value reference is given */
static int no_variables(const void *component, const char *call, const char *type_name, const unsigned vr[],
                        size_t nvr, int check_error) {
    Instance *c = begin(component);
    RtText t;
    char number[32];
    size_t k;
    if (c == NULL) return S_ERROR;
    if (check_error && in_error(c, call)) return finish(c, S_ERROR);
    if (nvr == 0) return finish(c, S_OK);
    rt_text_init(&t);
    rt_text_str(&t, call);
    rt_text_str(&t, ": unknown value reference in [");
    for (k = 0; k < nvr && vr != NULL; k++) {
        snprintf(number, sizeof number, "%s%u", k ? ", " : "", vr[k]);
        rt_text_str(&t, number);
    }
    rt_text_str(&t, "]; ");
    rt_text_str(&t, native_model.model_name);
    rt_text_str(&t, " has no ");
    rt_text_str(&t, type_name);
    rt_text_str(&t, " variables");
    return finish(c, fail(c, t.text));
}

/* ---- FMU state ------------------------------------------------------------------------- */

static void free_state(State *s) {
    if (s == NULL) return;
    free(s->r);
    free(s->s);
    free(s->i);
    free(s->b);
    s->magic = 0;
    free(s);
}

static State *new_state(void) {
    State *s = calloc(1, sizeof *s);
    if (s == NULL) return NULL;
    s->magic = STATE_MAGIC;
    s->r = calloc(native_model.n_real + 1, sizeof(double));
    s->s = calloc(native_model.n_state + 1, sizeof(double));
    s->i = calloc(native_model.n_integer + 1, sizeof(int));
    s->b = calloc(native_model.n_boolean + 1, sizeof(int));
    if (s->r == NULL || s->s == NULL || s->i == NULL || s->b == NULL) {
        free_state(s);
        return NULL;
    }
    return s;
}

static void copy_state(State *s, const Instance *c) {
    s->mode = c->mode;
    s->settable_mode = c->settable_mode;
    s->time = c->m.time;
    memcpy(s->r, c->m.r, native_model.n_real * sizeof(double));
    memcpy(s->s, c->m.s, native_model.n_state * sizeof(double));
    memcpy(s->i, c->m.i, native_model.n_integer * sizeof(int));
    memcpy(s->b, c->m.b, native_model.n_boolean * sizeof(int));
}

static int get_state(const void *component, const char *call, void **state) {
    Instance *c = begin(component);
    char text[256];
    State *s;
    if (c == NULL) return S_ERROR;
    if (state == NULL) {
        snprintf(text, sizeof text, "%s: FMUstate is NULL", call);
        return finish(c, fail(c, text));
    }
    s = (State *)*state;
    if (s == NULL || s->magic != STATE_MAGIC) s = new_state();
    if (s == NULL) {
        snprintf(text, sizeof text, "%s: out of memory", call);
        return finish(c, fail(c, text));
    }
    copy_state(s, c);
    *state = s;
    return finish(c, S_OK);
}

static int set_state(const void *component, const char *call, void *state) {
    Instance *c = begin(component);
    State *s = (State *)state;
    char text[256];
    if (c == NULL) return S_ERROR;
    if (s == NULL || s->magic != STATE_MAGIC) {
        snprintf(text, sizeof text, "%s: not an FMU state of %s", call, native_model.model_name);
        return finish(c, fail(c, text));
    }
    c->mode = s->mode;
    c->settable_mode = s->mode;   /* _set_fmu_state calls _update_settable */
    c->m.time = s->time;
    memcpy(c->m.r, s->r, native_model.n_real * sizeof(double));
    memcpy(c->m.s, s->s, native_model.n_state * sizeof(double));
    memcpy(c->m.i, s->i, native_model.n_integer * sizeof(int));
    memcpy(c->m.b, s->b, native_model.n_boolean * sizeof(int));
    /* _set_fmu_state: read_parameters() again, for what it keeps (its errors are this call's) */
    if ((c->mode == STEP || c->mode == TERMINATED) && !model_result(c, call, native_model.params(&c->m)))
        return finish(c, S_ERROR);
    return finish(c, S_OK);
}

static int forget_state(const void *component, void **state) {
    Instance *c = begin(component);
    if (c == NULL) return S_ERROR;
    if (state != NULL && *state != NULL && ((State *)*state)->magic == STATE_MAGIC) free_state((State *)*state);
    if (state != NULL) *state = NULL;
    return finish(c, S_OK);
}

/* serialised: magic, the guid's length and text, the sizes, then mode, settable mode, time and values */
static size_t serialized_size(void) {
    return 4 * sizeof(unsigned) + strlen(native_model.guid) + 2 * sizeof(int) + sizeof(double) +
           (native_model.n_real + native_model.n_state) * sizeof(double) +
           (native_model.n_integer + native_model.n_boolean) * sizeof(int) + 4 * sizeof(unsigned);
}

static int state_size(const void *component, const char *call, size_t *size) {
    Instance *c = begin(component);
    char text[256];
    if (c == NULL) return S_ERROR;
    if (size == NULL) {
        snprintf(text, sizeof text, "%s: size is NULL", call);
        return finish(c, fail(c, text));
    }
    *size = serialized_size();
    return finish(c, S_OK);
}

#define PUT(p, x, n) (memcpy((p), (x), (n)), (p) += (n))
#define TAKE(x, p, n) (memcpy((x), (p), (n)), (p) += (n))

static int serialize_state(const void *component, const char *call, const void *state, void *buffer, size_t size) {
    Instance *c = begin(component);
    const State *s = (const State *)state;
    unsigned header[4] = {STATE_MAGIC, 0, 0, 0}, sizes[4] = {native_model.n_real, native_model.n_integer,
                                                             native_model.n_boolean, native_model.n_state};
    char *p = buffer, text[256];
    if (c == NULL) return S_ERROR;
    if (s == NULL || s->magic != STATE_MAGIC || buffer == NULL || size < serialized_size()) {
        snprintf(text, sizeof text, "%s: not an FMU state of this FMU, or the buffer is too small", call);
        return finish(c, fail(c, text));
    }
    header[1] = (unsigned)strlen(native_model.guid);
    PUT(p, header, sizeof header);
    PUT(p, native_model.guid, header[1]);
    PUT(p, sizes, sizeof sizes);
    PUT(p, &s->mode, sizeof(int));
    PUT(p, &s->settable_mode, sizeof(int));
    PUT(p, &s->time, sizeof(double));
    PUT(p, s->r, native_model.n_real * sizeof(double));
    PUT(p, s->s, native_model.n_state * sizeof(double));
    PUT(p, s->i, native_model.n_integer * sizeof(int));
    PUT(p, s->b, native_model.n_boolean * sizeof(int));
    return finish(c, S_OK);
}

static int deserialize_state(const void *component, const char *call, const void *bytes, size_t size, void **state) {
    Instance *c = begin(component);
    unsigned header[4], sizes[4];
    const char *p = bytes;
    char text[256];
    State *s;
    size_t n = strlen(native_model.guid);
    if (c == NULL) return S_ERROR;
    snprintf(text, sizeof text, "%s: the bytes are not a serialized FMU state of this FMU", call);
    if (bytes == NULL || state == NULL || size != serialized_size()) return finish(c, fail(c, text));
    TAKE(header, p, sizeof header);
    if (header[0] != STATE_MAGIC || header[1] != n || memcmp(p, native_model.guid, n) != 0)
        return finish(c, fail(c, text));
    p += n;
    TAKE(sizes, p, sizeof sizes);
    if (sizes[0] != native_model.n_real || sizes[1] != native_model.n_integer || sizes[2] != native_model.n_boolean ||
        sizes[3] != native_model.n_state)
        return finish(c, fail(c, text));
    s = new_state();
    if (s == NULL) {
        snprintf(text, sizeof text, "%s: out of memory", call);
        return finish(c, fail(c, text));
    }
    TAKE(&s->mode, p, sizeof(int));
    TAKE(&s->settable_mode, p, sizeof(int));
    TAKE(&s->time, p, sizeof(double));
    TAKE(s->r, p, native_model.n_real * sizeof(double));
    TAKE(s->s, p, native_model.n_state * sizeof(double));
    TAKE(s->i, p, native_model.n_integer * sizeof(int));
    TAKE(s->b, p, native_model.n_boolean * sizeof(int));
    if (s->mode < INSTANTIATED || s->mode > ERROR) {
        free_state(s);
        return finish(c, fail(c, text));
    }
    *state = s;
    return finish(c, S_OK);
}

#endif
