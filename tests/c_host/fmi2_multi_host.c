/*
 * Several FMI 2.0 co-simulation FMUs in one C process (no Python in it but what the FMUs bring):
 * every FMU is loaded, then every one instantiated, initialised and stepped (all inputs at their
 * start values), one step of each in turn; the listed Real outputs of each are written at the end.
 *
 * usage: fmi2_multi_host [-p] STEPS STEP_SIZE UNZIPDIR MODEL_IDENTIFIER GUID VR[,VR...] [UNZIPDIR ...]
 *   -p  instantiate and initialise the FMUs at once, each on a thread of its own (released together
 *       from a barrier), as a host that sets up its FMUs in parallel does
 *   -k  keep going: set up every FMU even when one fails, run those that worked, exit 3 at the end
 * Output: one line per FMU, "MODEL v1 v2 ..." (%.17g).  The FMUs' messages go to stderr.
 * Exit code: 0 on success, 2 on a usage or load error, 3 when an FMU returns NULL or fmi2Error.
 */
#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_FMUS 32
#define MAX_VRS 64

typedef struct {
    const char *model;
    const char *guid;
    char resources[4200];
    int status;                /* of its set-up: 0, or 3 */
    fmi2Component c;
    fmi2ValueReference vr[MAX_VRS];
    size_t n_vr;
    fmi2InstantiateTYPE *instantiate;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2DoStepTYPE *step;
    fmi2GetRealTYPE *get_real;
    fmi2TerminateTYPE *terminate;
    fmi2FreeInstanceTYPE *free_instance;
} Fmu;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    va_list args;
    (void)env;
    fprintf(stderr, "[%s %d %s] ", name ? name : "", (int)status, category ? category : "");
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fprintf(stderr, "\n");
}

static fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
static pthread_barrier_t start_together;

#define CHECK(call, what)                                                           \
    do {                                                                            \
        fmi2Status s_ = (call);                                                     \
        if (s_ > fmi2Warning) {                                                     \
            fprintf(stderr, "%s: %s failed with status %d\n", f->model, what, (int)s_); \
            return 3;                                                               \
        }                                                                           \
    } while (0)

static int set_up(Fmu *f) {
    f->c = f->instantiate(f->model, fmi2CoSimulation, f->guid, f->resources, &callbacks, fmi2False, fmi2False);
    if (f->c == NULL) {
        fprintf(stderr, "%s: fmi2Instantiate returned NULL\n", f->model);
        return 3;
    }
    CHECK(f->setup(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    CHECK(f->enter(f->c), "fmi2EnterInitializationMode");
    CHECK(f->exit_init(f->c), "fmi2ExitInitializationMode");
    return 0;
}

static void *set_up_on_a_thread(void *fmu) {
    pthread_barrier_wait(&start_together);
    ((Fmu *)fmu)->status = set_up((Fmu *)fmu);
    return NULL;
}

int main(int argc, char **argv) {
    static Fmu fmus[MAX_FMUS];
    pthread_t threads[MAX_FMUS];
    char path[4200];
    size_t n = 0, i, k, steps;
    int parallel = 0, keep_going = 0, failed = 0;
    double h;
    for (; argc > 1 && argv[1][0] == '-' && argv[1][1] != '\0' && argv[1][2] == '\0'; argc--, argv++) {
        if (argv[1][1] == 'p') parallel = 1;
        else if (argv[1][1] == 'k') keep_going = 1;
        else break;
    }
    if (argc < 7 || (argc - 3) % 4 != 0 || (size_t)(argc - 3) / 4 > MAX_FMUS) {
        fprintf(stderr, "usage: fmi2_multi_host [-p] STEPS STEP_SIZE UNZIPDIR MODEL_IDENTIFIER GUID VR[,VR...] ...\n");
        return 2;
    }
    steps = (size_t)atol(argv[1]);
    h = atof(argv[2]);
    for (i = 3; i < (size_t)argc; i += 4, n++) {     /* load every FMU first */
        Fmu *f = &fmus[n];
        char *list = argv[i + 3], *item, *rest = NULL;
        void *library;
        snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", argv[i], argv[i + 1]);
        snprintf(f->resources, sizeof f->resources, "file://%s/resources", argv[i]);
        f->guid = argv[i + 2];
        if ((library = dlopen(path, RTLD_NOW | RTLD_LOCAL)) == NULL) {
            fprintf(stderr, "dlopen failed: %s\n", dlerror());
            return 2;
        }
        f->model = argv[i + 1];
        f->instantiate = (fmi2InstantiateTYPE *)dlsym(library, "fmi2Instantiate");
        f->setup = (fmi2SetupExperimentTYPE *)dlsym(library, "fmi2SetupExperiment");
        f->enter = (fmi2EnterInitializationModeTYPE *)dlsym(library, "fmi2EnterInitializationMode");
        f->exit_init = (fmi2ExitInitializationModeTYPE *)dlsym(library, "fmi2ExitInitializationMode");
        f->step = (fmi2DoStepTYPE *)dlsym(library, "fmi2DoStep");
        f->get_real = (fmi2GetRealTYPE *)dlsym(library, "fmi2GetReal");
        f->terminate = (fmi2TerminateTYPE *)dlsym(library, "fmi2Terminate");
        f->free_instance = (fmi2FreeInstanceTYPE *)dlsym(library, "fmi2FreeInstance");
        if (!f->instantiate || !f->setup || !f->enter || !f->exit_init || !f->step || !f->get_real ||
            !f->terminate || !f->free_instance) {
            fprintf(stderr, "%s: missing FMI functions\n", path);
            return 2;
        }
        for (item = strtok_r(list, ",", &rest); item != NULL && f->n_vr < MAX_VRS; item = strtok_r(NULL, ",", &rest))
            f->vr[f->n_vr++] = (fmi2ValueReference)strtoul(item, NULL, 10);
    }
    if (parallel) {
        pthread_barrier_init(&start_together, NULL, (unsigned)n);
        for (i = 0; i < n; i++) pthread_create(&threads[i], NULL, set_up_on_a_thread, &fmus[i]);
        for (i = 0; i < n; i++) pthread_join(threads[i], NULL);
    } else {
        for (i = 0; i < n; i++)
            if ((fmus[i].status = set_up(&fmus[i])) != 0 && !keep_going) break;
    }
    for (i = 0; i < n; i++) {
        if (fmus[i].status != 0 && !keep_going) return fmus[i].status;
        failed |= fmus[i].status != 0;
    }
    for (k = 0; k < steps; k++)
        for (i = 0; i < n; i++) {
            Fmu *f = &fmus[i];
            if (f->status != 0) continue;
            CHECK(f->step(f->c, (double)k * h, h, fmi2True), "fmi2DoStep");
        }
    for (i = 0; i < n; i++) {
        Fmu *f = &fmus[i];
        double values[MAX_VRS];
        if (f->status != 0) continue;
        CHECK(f->get_real(f->c, f->vr, f->n_vr, values), "fmi2GetReal");
        printf("%s", f->model);
        for (k = 0; k < f->n_vr; k++) printf(" %.17g", values[k]);
        printf("\n");
        CHECK(f->terminate(f->c), "fmi2Terminate");
        f->free_instance(f->c);
    }
    return failed ? 3 : 0;
}
