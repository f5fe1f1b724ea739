/* What the generated model C (model.c) and the FMI plumbing written once (native_fmi2.c) share. */
#ifndef NATIVE_MODEL_H
#define NATIVE_MODEL_H

#include "native_rt.h"

/* One variable as fmu_common/slave.py declares it: what the checks and their messages need. */
typedef struct {
    const char *name;
    char type;       /* 'R', 'I', 'B' */
    char causality;  /* 'p' parameter, 'i' input, 'o' output */
    unsigned vr;
    int n_items;               /* an enumeration: items 1..n_items; 0: not one */
    const char *items_text;    /* "1 (sign), 2 (tanh)" */
    int has_valid, valid_low_set, valid_high_set, valid_low_open, valid_high_open;
    double valid_low, valid_high;
    const char *valid_text;    /* str(Interval) */
    int has_recommended, rec_low_set, rec_high_set, rec_low_open, rec_high_open;
    double rec_low, rec_high;
    const char *recommended_text;
} NativeVariable;

/* The model's data of an instance (the plumbing's own fields follow it in native_fmi2.c). */
typedef struct NativeInstance {
    double *r;      /* Real values by value reference */
    int *i;         /* Integer values */
    int *b;         /* Boolean values */
    double *s;      /* the model's state_attributes, flattened */
    double time;
    RtText raised;  /* the repr of the model's own exception, when a function returns -2 */
    double *kept;   /* what read_parameters() computed that the init and step read (params sets it) */
    int parameter_path;   /* which of read_parameters()'s paths computed kept; -1: none yet */
} NativeInstance;

/* Generated functions return 0, the code of a Python exception (> 0), -1 after native_fail, or -2
   after the model raised its own exception (its repr in raised). */
typedef struct NativeModel {
    const char *model_name;
    const char *guid;
    unsigned n_real, n_integer, n_boolean, n_state, n_variables;
    const double *real_start;
    const int *integer_start, *boolean_start;
    const double *state_start;
    const NativeVariable *variables;
    unsigned n_kept;
    int (*params)(NativeInstance *c);               /* read_parameters(): sets kept, parameter_path */
    int (*init)(NativeInstance *c);                 /* params; compute_initial_outputs() */
    int (*step)(NativeInstance *c, double t, double h);  /* step(t, h) on kept */
    int (*extra_problems)(NativeInstance *c);       /* extra_parameter_problems(): native_problem each */
} NativeModel;

extern const NativeModel native_model;
extern const char *const native_exceptions[];  /* repr of Python's exception, by code */

void native_fail(NativeInstance *c, const char *message);
void native_log(NativeInstance *c, int status, const char *message);   /* the model's self.log(message, status) */
void native_problem(NativeInstance *c, int is_error, const char *message);

#endif
