/*
 * An FMI 2.0 co-simulation host of the tests' own, built for every platform of
 * fmu_build/native/platforms.py (Linux: dlopen, Windows: LoadLibrary) and run there (natively,
 * under Wine, under qemu): no Python in the process, so a platform's binary is all that runs.
 *
 * usage: platform_host PLAN [53]   (tests/test_native_platforms.py writes the plan; 53: the x87
 * precision control at 53 bits first, as Windows starts an x64 program, not Wine)
 * A plan is one call a line; a value is the 16 hex digits of a double's bits (exact both ways,
 * independent of the C library's printf and strtod):
 *   load SLOT LIBRARY GUID           fmi2Instantiate, instance name SLOT (after loading LIBRARY)
 *   setup|enter|exit|terminate|reset|free SLOT
 *   real SLOT N VR BITS ...          fmi2SetReal       int|bool SLOT N VR VALUE ...
 *   step SLOT T_BITS H_BITS          fmi2DoStep
 *   get SLOT N VR ...                fmi2GetReal: prints "get SLOT STATUS BITS ..."
 *   copy FROM TO N VR... VR...       fmi2GetReal of FROM, fmi2SetReal of TO (printed unless both OK)
 * Every other call prints "CALL SLOT STATUS"; the logger prints "log NAME STATUS CATEGORY MESSAGE".
 * Exit code: 0 after the plan, 2 if the plan or a library cannot be read.
 */
#include <inttypes.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
static Library open_library(const char *path) { return LoadLibraryA(path); }
static void *symbol(Library library, const char *name) { return (void *)GetProcAddress(library, name); }
#else
#include <dlfcn.h>
typedef void *Library;
static Library open_library(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *symbol(Library library, const char *name) { return dlsym(library, name); }
#endif

typedef struct {
    char name[32];
    fmi2Component c;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2SetBooleanTYPE *set_boolean;
    fmi2GetRealTYPE *get_real;
    fmi2DoStepTYPE *do_step;
} Slot;

#define MAX_SLOTS 32
#define MAX_VALUES 256
static Slot slots[MAX_SLOTS];
static int n_slots = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    char text[8192];
    va_list args;
    char *p;
    (void)env;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    for (p = text; *p; p++)
        if (*p == '\n' || *p == '\r') *p = '|';   /* one message, one line */
    printf("log %s %d %s %s\n", name, (int)status, category, text);
}

static double from_bits(const char *token) {
    uint64_t bits = (uint64_t)strtoull(token, NULL, 16);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

static void print_bits(double x) {
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    printf(" %016" PRIx64, bits);
}

static Slot *find(const char *name) {
    int k;
    for (k = 0; k < n_slots; k++)
        if (strcmp(slots[k].name, name) == 0) return &slots[k];
    printf("plan error: no slot %s\n", name);
    exit(2);
}

#define RESOLVE(field, fname)                                   \
    s->field = (fname##TYPE *)symbol(library, #fname);          \
    if (s->field == NULL) {                                     \
        printf("plan error: %s has no %s\n", path, #fname);     \
        exit(2);                                                \
    }

static void load(const char *name, const char *path, const char *guid) {
    static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    Library library = open_library(path);
    Slot *s;
    if (library == NULL || n_slots == MAX_SLOTS) {
        printf("plan error: cannot load %s\n", path);
        exit(2);
    }
    s = &slots[n_slots++];
    snprintf(s->name, sizeof s->name, "%s", name);
    RESOLVE(instantiate, fmi2Instantiate) RESOLVE(setup, fmi2SetupExperiment)
    RESOLVE(enter, fmi2EnterInitializationMode) RESOLVE(exit_init, fmi2ExitInitializationMode)
    RESOLVE(terminate, fmi2Terminate) RESOLVE(reset, fmi2Reset) RESOLVE(free_instance, fmi2FreeInstance)
    RESOLVE(set_real, fmi2SetReal) RESOLVE(set_integer, fmi2SetInteger) RESOLVE(set_boolean, fmi2SetBoolean)
    RESOLVE(get_real, fmi2GetReal) RESOLVE(do_step, fmi2DoStep)
    s->c = s->instantiate(s->name, fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    printf("load %s %s\n", name, s->c == NULL ? "null" : "ok");
}

static int count(const char *token) {
    int n = atoi(token);
    if (n < 0 || n > MAX_VALUES) {
        printf("plan error: %d values\n", n);
        exit(2);
    }
    return n;
}

int main(int argc, char **argv) {
    static char line[1 << 16];
    FILE *plan;
    if (argc < 2 || (plan = fopen(argv[1], "r")) == NULL) return 2;
#if defined(__x86_64__)
    {
        /* the x87 precision control: MinGW's libm (sin, cos, exp, pow) computes in x87 registers */
        unsigned short cw = 0x027f;
        if (argc > 2 && strcmp(argv[2], "53") == 0) __asm__ volatile("fldcw %0" : : "m"(cw));
        __asm__ volatile("fnstcw %0" : "=m"(cw));
        printf("x87 control word 0x%04x\n", cw);
    }
#endif
    while (fgets(line, sizeof line, plan) != NULL) {
        char *tokens[2 * MAX_VALUES + 8], *t;
        int n = 0;
        for (t = strtok(line, " \t\r\n"); t != NULL && n < 2 * MAX_VALUES + 8; t = strtok(NULL, " \t\r\n"))
            tokens[n++] = t;
        if (n == 0) continue;
        if (strcmp(tokens[0], "load") == 0 && n == 4) {
            load(tokens[1], tokens[2], tokens[3]);
            continue;
        }
        if (n < 2) {
            printf("plan error: %s\n", tokens[0]);
            return 2;
        }
        {
            Slot *s = find(tokens[1]);
            const char *call = tokens[0];
            fmi2ValueReference vr[MAX_VALUES], vr2[MAX_VALUES];
            fmi2Real real[MAX_VALUES];
            fmi2Integer integer[MAX_VALUES];
            fmi2Status status;
            int k, m;
            if (strcmp(call, "setup") == 0) status = s->setup(s->c, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            else if (strcmp(call, "enter") == 0) status = s->enter(s->c);
            else if (strcmp(call, "exit") == 0) status = s->exit_init(s->c);
            else if (strcmp(call, "terminate") == 0) status = s->terminate(s->c);
            else if (strcmp(call, "reset") == 0) status = s->reset(s->c);
            else if (strcmp(call, "free") == 0) {
                s->free_instance(s->c);
                printf("free %s\n", s->name);
                continue;
            } else if (strcmp(call, "step") == 0 && n == 4)
                status = s->do_step(s->c, from_bits(tokens[2]), from_bits(tokens[3]), fmi2True);
            else if ((strcmp(call, "real") == 0 || strcmp(call, "int") == 0 || strcmp(call, "bool") == 0) && n >= 3) {
                m = count(tokens[2]);
                if (n != 3 + 2 * m) return 2;
                for (k = 0; k < m; k++) {
                    vr[k] = (fmi2ValueReference)strtoul(tokens[3 + 2 * k], NULL, 10);
                    real[k] = from_bits(tokens[4 + 2 * k]);
                    integer[k] = atoi(tokens[4 + 2 * k]);
                }
                status = call[0] == 'r' ? s->set_real(s->c, vr, (size_t)m, real)
                         : call[0] == 'i' ? s->set_integer(s->c, vr, (size_t)m, integer)
                                          : s->set_boolean(s->c, vr, (size_t)m, integer);
            } else if (strcmp(call, "get") == 0 && n >= 3) {
                m = count(tokens[2]);
                if (n != 3 + m) return 2;
                for (k = 0; k < m; k++) vr[k] = (fmi2ValueReference)strtoul(tokens[3 + k], NULL, 10);
                status = s->get_real(s->c, vr, (size_t)m, real);
                printf("get %s %d", s->name, (int)status);
                for (k = 0; k < m; k++) print_bits(real[k]);
                printf("\n");
                continue;
            } else if (strcmp(call, "copy") == 0 && n >= 4) {
                Slot *to = find(tokens[2]);
                fmi2Status put;
                m = count(tokens[3]);
                if (n != 4 + 2 * m) return 2;
                for (k = 0; k < m; k++) {
                    vr[k] = (fmi2ValueReference)strtoul(tokens[4 + k], NULL, 10);
                    vr2[k] = (fmi2ValueReference)strtoul(tokens[4 + m + k], NULL, 10);
                }
                status = s->get_real(s->c, vr, (size_t)m, real);
                put = to->set_real(to->c, vr2, (size_t)m, real);
                if (status != fmi2OK || put != fmi2OK) printf("copy %s %d %s %d\n", s->name, (int)status, to->name, (int)put);
                continue;
            } else {
                printf("plan error: %s\n", call);
                return 2;
            }
            printf("%s %s %d\n", call, s->name, (int)status);
        }
    }
    fclose(plan);
    fflush(stdout);
    return 0;
}
