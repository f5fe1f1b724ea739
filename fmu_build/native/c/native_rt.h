/* The operations of traced Python that can raise there: the same double as Python's, and the code of
   Python's exception in *err where the guard holds (the first one raised wins).  Written once; the
   codes are fmu_build/native/trace.py's EXCEPTIONS. */
#ifndef NATIVE_RT_H
#define NATIVE_RT_H

/* C = Python needs each operation rounded on its own: no a*b+c fused into an FMA, whatever flags a
   build from these sources uses (fmpy's CMake build, a tool's source import); fast math is refused. */
#if defined(__FAST_MATH__)
#error "native FMU sources must not be compiled with -ffast-math (results would differ from the model's)"
#endif
#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#elif defined(__GNUC__)
#pragma GCC optimize("fp-contract=off")
#elif defined(_MSC_VER)
#pragma fp_contract(off)
#endif

#include <math.h>

#define RT_RAISE(code)                   \
    do {                                 \
        if (on && *err == 0) *err = (code); \
    } while (0)

static inline double rt_div(double a, double b, int *err, int on) {
    if (b == 0.0) RT_RAISE(1);
    return a / b;
}

static inline int rt_odd(double x) { return fmod(fabs(x), 2.0) == 1.0; }

/* CPython's float_pow (Objects/floatobject.c), case by case */
static inline double rt_pow(double iv, double iw, int *err, int on) {
    int negate = 0;
    double ix;
    if (iw == 0.0) return 1.0;
    if (isnan(iv)) return iv;
    if (isnan(iw)) return iv == 1.0 ? 1.0 : iw;
    if (isinf(iw)) {
        iv = fabs(iv);
        if (iv == 1.0) return 1.0;
        if ((iw > 0.0) == (iv > 1.0)) return fabs(iw);
        return 0.0;
    }
    if (isinf(iv)) {
        int odd = rt_odd(iw);
        if (iw > 0.0) return odd ? iv : fabs(iv);
        return odd ? copysign(0.0, iv) : 0.0;
    }
    if (iv == 0.0) {
        int odd = rt_odd(iw);
        if (iw < 0.0) {
            RT_RAISE(2);
            return HUGE_VAL;
        }
        return odd ? iv : 0.0;
    }
    if (iv < 0.0) {
        if (iw != floor(iw)) {
            RT_RAISE(8);
            return NAN;
        }
        iv = -iv;
        negate = rt_odd(iw);
    }
    if (iv == 1.0) return negate ? -1.0 : 1.0;
    ix = pow(iv, iw);
    if (isinf(ix)) RT_RAISE(3);
    return negate ? -ix : ix;
}

/* CPython's math_1: r = f(x); nan from a number: domain error; inf from a finite x: range error
   (overflow_code, for exp) */
static inline double rt_math1(double r, double x, int overflow_code, int *err, int on) {
    if (isnan(r) && !isnan(x)) RT_RAISE(4);
    else if (isinf(r) && isfinite(x)) RT_RAISE(overflow_code);
    return r;
}

static inline double rt_ceil(double x, int *err, int on) {
    if (isinf(x)) RT_RAISE(6);
    if (isnan(x)) RT_RAISE(7);
    return ceil(x);
}

static inline double rt_floor(double x, int *err, int on) {
    if (isinf(x)) RT_RAISE(6);
    if (isnan(x)) RT_RAISE(7);
    return floor(x);
}

/* Primitives (fmu_common.traceable.primitive): in = the arguments flattened, out = the results */
void rt_jacobi_eigenvalues(int n_in, double *in, double *out);

/* Messages: text built piece by piece, truncated (never overrun) at its size */
typedef struct {
    char text[4096];
    unsigned long n;
} RtText;

void rt_text_init(RtText *t);
void rt_text_str(RtText *t, const char *s);
void rt_text_repr(RtText *t, double x);   /* Python's repr(float) */
void rt_text_int(RtText *t, double x);    /* Python's repr(int) of an integral double */
void rt_text_bool(RtText *t, double x);   /* "True" / "False" */
void rt_text_g(RtText *t, double x, int precision);   /* Python's format(x, ".<precision>g") */
void rt_text_format(RtText *t, const char *template, ...);   /* a message in one call: native_rt.c */

/* FmuSlave._apply_start_values: the values of <resources>/start_values.json into m (of model), if
   the file is there; 1 and the message in error if it cannot be used (the values before the problem
   stay set, as in Python).  resource_location: FMI 2's URI (file:///...) or FMI 3's folder path. */
struct NativeInstance;
struct NativeModel;
int rt_start_values(struct NativeInstance *m, const struct NativeModel *model, const char *resource_location,
                    RtText *error);

#endif
