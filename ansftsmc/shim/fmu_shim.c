/*
 * FMI 2.0 co-simulation shim in front of pythonfmu's binary (libpythonfmu-export.so).
 *
 * Why: pythonfmu's Linux binary does not link libpython, so a C host (fmusim,
 * the FMI Compliance Checker, OMSimulator, ...) fails with "undefined symbol:
 * _Py_NoneStruct" unless the user preloads libpython; and pythonfmu reports
 * every Python exception as fmi2Fatal, although a rejected parameter affects
 * one instance only.  This shim, built as binaries/linux64/<modelIdentifier>.so:
 *
 *   1. loads libpython with RTLD_GLOBAL unless the host already has Python:
 *      first $ANSFTSMC_LIBPYTHON, then the interpreter the FMU was built with
 *      (SHIM_BUILD_LIBPYTHON), then the python3 found on PATH;
 *   2. loads libpythonfmu-export.so from its own directory and forwards every
 *      fmi2 call to it;
 *   3. turns fmi2Fatal into fmi2Error when the model logged the error itself
 *      (category logStatusError: an expected, reported failure of this
 *      instance), drops pythonfmu's duplicate "Fatal py exception" report, and
 *      returns at least fmi2Warning when the model logged a warning (unless
 *      ANSFTSMC_WARNINGS_AS_OK=1: then fmi2OK, the message still logged as a
 *      warning, for hosts such as OMSimulator that stop on any status but fmi2OK);
 *   4. always forwards warnings and errors to the host logger, and other
 *      messages only when the host enabled debug logging;
 *   5. keeps freed instances in a pool, reset, and hands them out again on the
 *      next fmi2Instantiate of the same FMU: pythonfmu's own instantiation
 *      leaks about 1 kB of Python objects and a sys.path entry each time, so a
 *      host that instantiates and frees thousands of times would grow without
 *      bound.  A pooled instance is reset with fmi2Reset, which pythonfmu
 *      implements by creating a fresh Python model object;
 *   6. makes freed handles inert: the host never gets a pointer to memory that
 *      is freed or reused, and every call on a freed, foreign or NULL handle
 *      returns fmi2Error (fmi2FreeInstance: does nothing) -- see "Handles";
 *   7. refuses every call (fmi2Error, logged) once the Python interpreter has
 *      been finalised or is finalising, instead of crashing in pythonfmu;
 *   8. keeps one Python thread state per host thread that has none, so that
 *      pythonfmu's PyGILState_Ensure/Release on every call only takes and
 *      gives back the GIL instead of creating and destroying a thread state
 *      -- see "Thread states";
 *   9. checks fmi2Instantiate's arguments (instance name, type, GUID, resource
 *      location: any correct file URI, percent-encoded or not), on which
 *      pythonfmu would crash, and refuses bad ones with a message -- see
 *      resources_folder;
 *  10. releases pythonfmu's Python state at process exit before pythonfmu's
 *      static destructors run (see release_at_exit below);
 *  11. lets one host thread at a time into Python, through a gate shared by every
 *      FMU of the process, at which the others spin briefly before they sleep, so
 *      that a host stepping several FMUs on several threads at once hands the GIL
 *      over without a futex wake-up and a sleep per call -- see "The gate".
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <pthread.h>
#include <sched.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/mman.h>
#include <time.h>

#include "fmi2Functions.h"

#ifndef SHIM_BUILD_LIBPYTHON
#define SHIM_BUILD_LIBPYTHON ""
#endif

/* what a Shim is doing; the host never sees a Shim, only its current handle (see "Handles") */
enum { SHIM_LIVE = 1, SHIM_POOLED, SHIM_DEAD };

typedef struct Shim {
    struct Shim *next_free;         /* pool link */
    struct Shim *next_live;         /* link in its bucket of the handle table */
    fmi2Component handle;           /* what the host holds while it is live, else NULL */
    int state;                      /* SHIM_LIVE, SHIM_POOLED or SHIM_DEAD */
    char *pool_key;                 /* type, GUID and resource location it was made for */
    char *instance_name;
    fmi2Component inner;
    fmi2CallbackFunctions host;     /* the host's callbacks */
    fmi2CallbackFunctions own;      /* what the inner library gets: our logger */
    int logging_on;
    int error_logged;               /* the model logged an fmi2Error during this call */
    fmi2Status worst_logged;        /* worst model status logged during this call */
    size_t n_categories;
    char **categories;
} Shim;

/* every FMI 2.0 co-simulation function, once */
#define FMI2_FUNCTIONS(X) \
    X(fmi2GetTypesPlatform) \
    X(fmi2GetVersion) \
    X(fmi2SetDebugLogging) \
    X(fmi2Instantiate) \
    X(fmi2FreeInstance) \
    X(fmi2SetupExperiment) \
    X(fmi2EnterInitializationMode) \
    X(fmi2ExitInitializationMode) \
    X(fmi2Terminate) \
    X(fmi2Reset) \
    X(fmi2GetReal) \
    X(fmi2GetInteger) \
    X(fmi2GetBoolean) \
    X(fmi2GetString) \
    X(fmi2SetReal) \
    X(fmi2SetInteger) \
    X(fmi2SetBoolean) \
    X(fmi2SetString) \
    X(fmi2GetFMUstate) \
    X(fmi2SetFMUstate) \
    X(fmi2FreeFMUstate) \
    X(fmi2SerializedFMUstateSize) \
    X(fmi2SerializeFMUstate) \
    X(fmi2DeSerializeFMUstate) \
    X(fmi2GetDirectionalDerivative) \
    X(fmi2SetRealInputDerivatives) \
    X(fmi2GetRealOutputDerivatives) \
    X(fmi2DoStep) \
    X(fmi2CancelStep) \
    X(fmi2GetStatus) \
    X(fmi2GetRealStatus) \
    X(fmi2GetIntegerStatus) \
    X(fmi2GetBooleanStatus) \
    X(fmi2GetStringStatus)

static struct {
    void *handle;
    char path[4096];                /* of libpythonfmu-export.so */
    void (*finalize)(void);         /* its finalizePythonInterpreter */
    int host_python;                /* Python ran before it was loaded (its PyState does not own it) */
    char error[8192];
#define DECLARE(name) name##TYPE *name;
    FMI2_FUNCTIONS(DECLARE)
#undef DECLARE
} lib;

/* the few Python C-API functions the shim needs, resolved at run time (libpython is not linked) */
static struct {
    int (*IsInitialized)(void);
    int (*IsFinalizing)(void); /* Py_IsFinalizing (3.13) or _Py_IsFinalizing (3.x); may be missing */
    int (*GILState_Ensure)(void);
    void (*GILState_Release)(int);
    void *(*GILState_GetThisThreadState)(void);
    void *(*Eval_SaveThread)(void);
    void (*Eval_RestoreThread)(void *);
    void (*ThreadState_Clear)(void *);
    void (*ThreadState_Delete)(void *);
    int (*GILState_Check)(void);
    void *(*Import_AddModule)(const char *);
    void *(*Module_GetDict)(void *);
    void *(*Dict_SetDefault)(void *, void *, void *);
    void *(*Unicode_FromString)(const char *);
    void *(*Capsule_New)(void *, const char *, void *);
    void *(*Capsule_GetPointer)(void *, const char *);
    void (*DecRef)(void *);
    void (*Err_Clear)(void);
} py;
#define PYGILSTATE_UNLOCKED 1 /* enum {PyGILState_LOCKED, PyGILState_UNLOCKED} of pystate.h */

static pthread_once_t load_once = PTHREAD_ONCE_INIT;
static pthread_mutex_t pool_lock = PTHREAD_MUTEX_INITIALIZER; /* the pool and the handle table */
static struct Shim *pool = NULL;
static int unloaded = 0;      /* set by unload(): every call is refused from then on */
static int warnings_as_ok = 0; /* ANSFTSMC_WARNINGS_AS_OK=1: a logged warning does not make fmi2Warning */

/*
 * pythonfmu 0.7 keeps its Python state (a PyState) in a global std::shared_ptr, `pyState`, and
 * resets it in finalizePythonInterpreter, which it calls from an __attribute__((destructor)).
 * When its library is unloaded by dlclose, that destructor runs first and the shared_ptr's static
 * destructor then finds it empty.  At process exit the order is the other way round: static
 * destructors are exit handlers (__cxa_atexit), run by exit() before _dl_fini calls the
 * libraries' destructors.  So the shared_ptr's destructor frees the PyState block, and then
 * finalizePythonInterpreter, finding the stale pointer still in the destroyed shared_ptr,
 * decrements the reference count inside the freed block: a write to freed memory, which corrupts
 * malloc's free lists if the block is in one (an abort at exit, "corrupted double-linked list",
 * in whichever free comes next, e.g. libgfortran's destructor), and goes unnoticed otherwise.
 * It happens in every process in which libpythonfmu-export.so is still loaded at exit, and the
 * first copy loaded in a process always is: it defines STB_GNU_UNIQUE symbols, which makes it
 * impossible to unload (dlclose leaves it in place).
 *
 * The fix: call finalizePythonInterpreter ourselves before those static destructors run, so that
 * it releases the PyState through the shared_ptr, as pythonfmu meant, and leaves the pointer empty
 * for the static destructor and the destructor:
 *   - while this shim is loaded, from an exit handler registered right after the library was
 *     loaded (exit handlers run last registered, first);
 *   - when the host unloads this shim (see unload): right away if the host runs Python itself
 *     (releasing the PyState then only joins its thread, which has already ended); otherwise the
 *     PyState initialised Python and finalises it when released, while other FMUs may still use
 *     it, so from an exit handler again, whose code (the library's) is kept loaded until then.
 */
extern int __cxa_atexit(void (*function)(void *), void *argument, void *dso_handle);

/* Exit handler of this shim (atexit: it is also run, after unload, if the host dlcloses the shim). */
static void release_at_exit(void) {
    if (!__atomic_load_n(&unloaded, __ATOMIC_ACQUIRE) && lib.handle != NULL && lib.finalize != NULL) lib.finalize();
}
static int python_seen = 0;   /* Python was running once: if it no longer is, it was finalised */

/*
 * Handles.  What fmi2Instantiate returns is not the address of the Shim but a fresh, unique
 * address taken from a range of address space this shim reserved (mmap PROT_NONE, nothing
 * behind it, never dereferenced), in steps of 16 bytes; a table (under pool_lock) maps the
 * handles of live instances to their Shim.  fmi2FreeInstance removes the handle from the table,
 * so every later call with it -- fmi2Terminate, a second fmi2FreeInstance (OMSimulator does
 * both after a failed initialisation) -- finds nothing, returns fmi2Error and touches no
 * memory.  A handle is never issued twice while this library is loaded, so a pooled Shim
 * handed to a new fmi2Instantiate gets a new handle, and stale calls on the old one cannot
 * reach the new instance.  NULL, junk and other FMUs' handles (other shims reserve other
 * ranges) are not in the table either.  A handle can be removed from the table once only, so
 * the pool cannot hold a Shim twice.  Shim structs themselves are kept (pooled, or leaked if
 * they cannot be reset) until unload, so even a call racing with fmi2FreeInstance of the same
 * instance, which FMI forbids, reads valid memory.  Cost: 16 bytes of address space (no memory)
 * per fmi2Instantiate, in 16 MiB reservations; a lookup under a mutex per call.
 */
#define HANDLE_STEP 16
#define HANDLE_RANGE ((size_t)16 << 20)
#define HANDLE_BUCKETS 256
typedef struct Range {
    struct Range *previous;
    char *base, *next, *end;
} Range;
static Range *handle_range = NULL;
static Shim *live_shims[HANDLE_BUCKETS];

static size_t bucket_of(fmi2Component handle) { return ((uintptr_t)handle / HANDLE_STEP) % HANDLE_BUCKETS; }

/* a handle never issued before; NULL if no address space is left (call with pool_lock held) */
static fmi2Component new_handle(void) {
    fmi2Component handle;
    if (handle_range == NULL || handle_range->next == handle_range->end) {
        Range *range = (Range *)malloc(sizeof(Range));
        void *base = mmap(NULL, HANDLE_RANGE, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
        if (range == NULL || base == MAP_FAILED) {
            free(range);
            if (base != MAP_FAILED) munmap(base, HANDLE_RANGE);
            return NULL;
        }
        range->previous = handle_range;
        range->base = range->next = (char *)base;
        range->end = range->base + HANDLE_RANGE;
        handle_range = range;
    }
    handle = handle_range->next;
    handle_range->next += HANDLE_STEP;
    return handle;
}

/* give s a new handle and make it live; returns the handle, or NULL */
static fmi2Component make_live(Shim *s) {
    fmi2Component handle;
    pthread_mutex_lock(&pool_lock);
    handle = new_handle();
    if (handle != NULL) {
        s->handle = handle;
        s->state = SHIM_LIVE;
        s->next_live = live_shims[bucket_of(handle)];
        live_shims[bucket_of(handle)] = s;
    }
    pthread_mutex_unlock(&pool_lock);
    return handle;
}

/* the live Shim of handle c, or NULL (freed, foreign, NULL, junk, or the shim is unloaded);
   with remove, c is also taken out of the table: this succeeds once per handle */
static Shim *find_live(fmi2Component c, int remove) {
    Shim **link, *s = NULL;
    if (c == NULL || __atomic_load_n(&unloaded, __ATOMIC_ACQUIRE)) return NULL;
    pthread_mutex_lock(&pool_lock);
    for (link = &live_shims[bucket_of(c)]; *link != NULL; link = &(*link)->next_live) {
        if ((*link)->handle == c) {
            s = *link;
            if (remove) {
                *link = s->next_live;
                s->next_live = NULL;
                s->handle = NULL;
                s->state = SHIM_DEAD; /* until it is pooled */
            }
            break;
        }
    }
    pthread_mutex_unlock(&pool_lock);
    return s;
}

/*
 * Thread states.  pythonfmu wraps every call in PyGILState_Ensure/Release.  On a thread that
 * has no Python thread state -- every thread of a C host (pythonfmu initialises Python on a
 * thread of its own, then releases the GIL), libcosim's workers, ... -- that creates and
 * destroys a thread state per call, which costs more than many a model's step.  So before
 * forwarding a call from such a thread the shim does PyGILState_Ensure once (a new thread
 * state, registered as this thread's, with the GIL) and PyEval_SaveThread (the GIL is given
 * back; the thread state stays this thread's, with its PyGILState counter at 1).  pythonfmu's
 * Ensure/Release then find it and only take and release the GIL.  Threads that have a thread
 * state are left alone: Python's own threads, which may hold the GIL during the call (a
 * thread with no thread state cannot hold it, so the shim's Ensure never waits on itself).
 * When such a thread exits, a pthread key destructor puts its thread state on a list, without
 * touching Python: taking the GIL there could deadlock a host that holds the GIL while it joins
 * its worker threads.  The next call into the shim that runs Python deletes the listed thread
 * states (PyThreadState_Clear and PyThreadState_Delete, with the GIL).  If Python is finalised
 * first, they went with the interpreter and the list is only freed.
 * Compile with -DSHIM_NO_THREAD_STATE_CACHE to leave it out (for the benchmark).
 */
typedef struct Kept {
    struct Kept *next;
    void *thread_state;
} Kept;
static pthread_key_t thread_state_key;
static int thread_state_key_made = 0;
static Kept *exited = NULL; /* thread states of exited threads, under pool_lock */

static int python_running(void) {
    if (py.IsInitialized == NULL || !py.IsInitialized()) return 0;
    return py.IsFinalizing == NULL || !py.IsFinalizing();
}

static void thread_exits(void *kept) { /* the key's destructor: no Python here */
    Kept *k = (Kept *)kept;
    pthread_mutex_lock(&pool_lock);
    k->next = exited;
    exited = k;
    pthread_mutex_unlock(&pool_lock);
}

/* delete the thread states of exited threads; call with Python running (takes the GIL) */
static void delete_exited(void) {
    Kept *k, *next;
    int gil;
    if (__atomic_load_n(&exited, __ATOMIC_RELAXED) == NULL) return;
    pthread_mutex_lock(&pool_lock);
    k = exited;
    exited = NULL;
    pthread_mutex_unlock(&pool_lock);
    gil = py.GILState_Ensure();
    for (; k != NULL; k = next) {
        next = k->next;
        py.ThreadState_Clear(k->thread_state);
        py.ThreadState_Delete(k->thread_state);
        free(k);
    }
    py.GILState_Release(gil);
}

/* call with Python running */
static void keep_thread_state(void) {
#ifndef SHIM_NO_THREAD_STATE_CACHE
    Kept *k;
    int gil;
    delete_exited();
    if (!thread_state_key_made || py.GILState_GetThisThreadState() != NULL) return;
    if ((k = (Kept *)calloc(1, sizeof(Kept))) == NULL) return;
    gil = py.GILState_Ensure();
    if (gil != PYGILSTATE_UNLOCKED) { /* only a thread with a thread state gets this */
        py.GILState_Release(gil);
        free(k);
        return;
    }
    k->thread_state = py.Eval_SaveThread();
    if (pthread_setspecific(thread_state_key, k) != 0) {
        py.Eval_RestoreThread(k->thread_state);
        py.GILState_Release(gil); /* the thread state's last reference: deleted */
        free(k);
    }
#endif
}


/*
 * The gate.  pythonfmu takes the GIL for each call and gives it back after it.  When a host
 * calls FMUs on several threads at once (Ecos's worker threads; libcosim's, with more than
 * two CPUs), a thread that finds the GIL taken sleeps on CPython's condition variable until
 * the holder drops it: a futex wake-up, a sleep and often an inter-processor interrupt per
 * call, which cost more than the call on a virtual machine.  So every call from a thread
 * that does not hold the GIL first passes a gate -- a mutex shared by every FMU with this
 * shim in the process -- and a thread that finds the gate shut spins on it for up to
 * SHIM_SPIN_US microseconds (ANSFTSMC_SHIM_SPIN_US overrides; 0, or a single CPU: never)
 * before it sleeps on the mutex.  The holder releases the GIL before the gate, so the next
 * thread takes both without waiting, and nothing ever waits on the GIL inside the gate but
 * the holder.  A thread that holds the GIL (a Python thread calling through ctypes.PyDLL,
 * a host logger called back by the model) skips the gate: waiting there while holding the
 * GIL would deadlock against the gate's holder, which waits for the GIL.  Calls nested on
 * the gate's holder pass through.  The gate is shared through the interpreter, which all
 * FMUs of a process share: a capsule in the sys module, made by the first shim copy that
 * needs it (its memory, the capsule's name included, is never freed: the capsule outlives
 * the library of the FMU that made it, which the host may unload).
 * The gate is only a shortcut (the GIL keeps Python safe without it), so no thread waits at it
 * for longer than SHIM_GATE_WAIT_US: then it goes on without the gate and waits for the GIL as
 * it would without the shim.  The holder may have released the GIL inside its call -- a model
 * sleeping, doing I/O or waiting for another thread (which may itself be waiting at the gate),
 * pythonfmu's logger call after an exception -- or may never leave (a thread that Python ends
 * in its call while it finalises); waiting at the gate for it would hold up, or deadlock, calls
 * that the GIL alone lets through.
 */
#ifndef SHIM_SPIN_US
#define SHIM_SPIN_US 50
#endif
#ifndef SHIM_GATE_WAIT_US
#define SHIM_GATE_WAIT_US 10000
#endif
#define GATE_NAME "_ansftsmc_shim_gate_v1"
#define GATE_MAGIC 0x616e7367u /* a capsule of that name that is not a gate is not used as one */
typedef struct Gate {
    unsigned magic;      /* GATE_MAGIC */
    pthread_mutex_t mutex;
    int shut;            /* a thread holds the mutex (what the spinners read) */
    int depth;           /* nesting of the holder's calls */
    pthread_t holder;    /* valid while depth > 0 */
    char name[32];       /* the capsule's name: it must outlive the shim copy that made it */
} Gate;
static Gate *gate = NULL;        /* the process's gate, once found */
static int gate_fork_handler = 0; /* gate_after_fork is registered (in load: not under the GIL, which a
                                     fork handler of another library may take while glibc holds its
                                     atfork lock) */
static int gate_looked_up = 0;   /* looked for it (found or not: only once) */
static long spin_ns = -1;        /* how long to spin at a shut gate */

static void relax(void) {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    __asm__ __volatile__("yield");
#endif
}

static long elapsed_ns(const struct timespec *since) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (now.tv_sec - since->tv_sec) * 1000000000L + (now.tv_nsec - since->tv_nsec);
}

/* In a child made by fork(), only the forking thread runs: a gate shut by another thread of the
   parent would stay shut for ever.  (Every copy of the shim registers this; glibc drops a
   library's handlers when it is unloaded.) */
static void gate_after_fork(void) {
    Gate *g = __atomic_load_n(&gate, __ATOMIC_ACQUIRE);
    if (g == NULL || (g->depth > 0 && pthread_equal(g->holder, pthread_self()))) return; /* (ours: kept) */
    pthread_mutex_init(&g->mutex, NULL);
    g->shut = 0;
    g->depth = 0;
}

/* find or make the process's gate; call with Python running, once per shim copy */
static void look_up_gate(void) {
    cpu_set_t cpus;
    const char *spin = getenv("ANSFTSMC_SHIM_SPIN_US");
    void *sys_module, *sys_dict = NULL, *key, *capsule = NULL, *found = NULL;
    Gate *made;
    int gil;
    if (__atomic_exchange_n(&gate_looked_up, 1, __ATOMIC_ACQ_REL)) return;
    spin_ns = 1000L * (spin != NULL && spin[0] != '\0' ? atol(spin) : SHIM_SPIN_US);
    if (spin_ns < 0) spin_ns = 0;
    if (sched_getaffinity(0, sizeof cpus, &cpus) == 0 && CPU_COUNT(&cpus) < 2) spin_ns = 0;
    if (!py.GILState_Check || !py.Import_AddModule || !py.Module_GetDict || !py.Dict_SetDefault ||
        !py.Unicode_FromString || !py.Capsule_New || !py.Capsule_GetPointer || !py.DecRef || !py.Err_Clear)
        return;
    if ((made = (Gate *)calloc(1, sizeof(Gate))) == NULL) return;
    made->magic = GATE_MAGIC;
    pthread_mutex_init(&made->mutex, NULL);
    snprintf(made->name, sizeof made->name, "%s", GATE_NAME);
    gil = py.GILState_Ensure();
    /* new references: key, capsule; borrowed: the rest */
    key = py.Unicode_FromString(GATE_NAME);
    sys_module = key != NULL ? py.Import_AddModule("sys") : NULL;
    if (sys_module != NULL) sys_dict = py.Module_GetDict(sys_module);
    if (sys_dict != NULL) capsule = py.Capsule_New(made, made->name, NULL);
    if (capsule != NULL) found = py.Dict_SetDefault(sys_dict, key, capsule); /* atomic under the GIL */
    if (found != NULL) {
        Gate *shared = (Gate *)py.Capsule_GetPointer(found, GATE_NAME);
        if (shared != NULL && shared->magic == GATE_MAGIC && gate_fork_handler)
            __atomic_store_n(&gate, shared, __ATOMIC_RELEASE);
        if (found == capsule) made = NULL;   /* ours is the process's gate now */
    }
    py.Err_Clear();
    if (capsule != NULL) py.DecRef(capsule);
    if (key != NULL) py.DecRef(key);
    py.GILState_Release(gil);
    free(made);   /* another copy's gate was there first, or none could be shared */
}

/* pass the gate before a call into pythonfmu; returns whether gate_leave must follow */
static int gate_enter(void) {
    Gate *g = __atomic_load_n(&gate, __ATOMIC_ACQUIRE);
    pthread_t self = pthread_self();
    struct timespec start;
    unsigned spins = 0;
    if (g == NULL || py.GILState_Check()) return 0;
    if (__atomic_load_n(&g->depth, __ATOMIC_ACQUIRE) > 0 &&
        pthread_equal(__atomic_load_n(&g->holder, __ATOMIC_RELAXED), self)) {
        /* a call from a host callback made without the GIL (only the holder sees itself) */
        __atomic_store_n(&g->depth, g->depth + 1, __ATOMIC_RELAXED);
        return 1;
    }
    if (pthread_mutex_trylock(&g->mutex) != 0) {
        int got = 0;
        if (spin_ns > 0) {
            clock_gettime(CLOCK_MONOTONIC, &start);
            while (!got) {
                if (!__atomic_load_n(&g->shut, __ATOMIC_RELAXED)) got = pthread_mutex_trylock(&g->mutex) == 0;
                if (got) break;
                relax();
                if ((++spins & 63) == 0 && elapsed_ns(&start) > spin_ns) break;
            }
        }
        if (!got) {
            struct timespec deadline;
            clock_gettime(CLOCK_REALTIME, &deadline);
            deadline.tv_sec += SHIM_GATE_WAIT_US / 1000000;
            deadline.tv_nsec += (long)(SHIM_GATE_WAIT_US % 1000000) * 1000L;
            if (deadline.tv_nsec >= 1000000000L) {
                deadline.tv_sec++;
                deadline.tv_nsec -= 1000000000L;
            }
            if (pthread_mutex_timedlock(&g->mutex, &deadline) != 0) return 0; /* on, without the gate */
        }
    }
    __atomic_store_n(&g->shut, 1, __ATOMIC_RELAXED);
    __atomic_store_n(&g->holder, self, __ATOMIC_RELAXED);
    __atomic_store_n(&g->depth, 1, __ATOMIC_RELEASE);
    return 1;
}

/* for tests and diagnostics: the process's gate as this copy of the shim uses it (NULL before
   the first call after an fmi2Instantiate, or if the gate could not be shared) */
const void *ansftsmc_shim_gate(void) { return __atomic_load_n(&gate, __ATOMIC_ACQUIRE); }

static void gate_leave(int entered) {
    Gate *g = gate;
    if (!entered) return;
    if (g->depth > 1) {
        __atomic_store_n(&g->depth, g->depth - 1, __ATOMIC_RELAXED);
        return;
    }
    __atomic_store_n(&g->depth, 0, __ATOMIC_RELEASE);
    __atomic_store_n(&g->shut, 0, __ATOMIC_RELAXED);
    pthread_mutex_unlock(&g->mutex);
}

static void *open_libpython(const char *path) {
    if (path == NULL || path[0] == '\0') return NULL;
    return dlopen(path, RTLD_NOW | RTLD_GLOBAL);
}

static void *libpython_of_path_python3(void) {
    char path[4096] = "";
    FILE *p = popen("python3 -c \"import os, sysconfig; print(os.path.join("
                    "sysconfig.get_config_var('LIBDIR') or '', sysconfig.get_config_var('LDLIBRARY') or ''))\""
                    " 2>/dev/null", "r");
    if (p == NULL) return NULL;
    if (fgets(path, sizeof path, p) == NULL) path[0] = '\0';
    pclose(p);
    path[strcspn(path, "\r\n")] = '\0';
    return open_libpython(path);
}

static void load(void) {
    Dl_info info;
    char path[4096];
    char *slash;
    void *python = RTLD_DEFAULT;
    int (*host_running)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");

    lib.host_python = host_running != NULL && host_running();
    if (host_running == NULL) {
        if (!(python = open_libpython(getenv("ANSFTSMC_LIBPYTHON"))) &&
            !(python = open_libpython(SHIM_BUILD_LIBPYTHON)) &&
            !(python = libpython_of_path_python3())) {
            snprintf(lib.error, sizeof lib.error,
                     "cannot load libpython: set ANSFTSMC_LIBPYTHON to the path of a shared libpython3"
                     " (built with %s), or put a python3 built with --enable-shared on PATH",
                     SHIM_BUILD_LIBPYTHON[0] ? SHIM_BUILD_LIBPYTHON : "an unknown interpreter");
            return;
        }
    }
#define PYTHON(field, name) *(void **)&py.field = dlsym(python, name)
    PYTHON(IsInitialized, "Py_IsInitialized");
    PYTHON(IsFinalizing, "Py_IsFinalizing");
    if (py.IsFinalizing == NULL) PYTHON(IsFinalizing, "_Py_IsFinalizing");
    PYTHON(GILState_Ensure, "PyGILState_Ensure");
    PYTHON(GILState_Release, "PyGILState_Release");
    PYTHON(GILState_GetThisThreadState, "PyGILState_GetThisThreadState");
    PYTHON(Eval_SaveThread, "PyEval_SaveThread");
    PYTHON(Eval_RestoreThread, "PyEval_RestoreThread");
    PYTHON(ThreadState_Clear, "PyThreadState_Clear");
    PYTHON(ThreadState_Delete, "PyThreadState_Delete");
    PYTHON(GILState_Check, "PyGILState_Check");
    PYTHON(Import_AddModule, "PyImport_AddModule");
    PYTHON(Module_GetDict, "PyModule_GetDict");
    PYTHON(Dict_SetDefault, "PyDict_SetDefault");
    PYTHON(Unicode_FromString, "PyUnicode_FromString");
    PYTHON(Capsule_New, "PyCapsule_New");
    PYTHON(Capsule_GetPointer, "PyCapsule_GetPointer");
    PYTHON(DecRef, "Py_DecRef");
    PYTHON(Err_Clear, "PyErr_Clear");
#undef PYTHON
    if (!py.IsInitialized || !py.GILState_Ensure || !py.GILState_Release || !py.GILState_GetThisThreadState ||
        !py.Eval_SaveThread || !py.Eval_RestoreThread || !py.ThreadState_Clear || !py.ThreadState_Delete) {
        snprintf(lib.error, sizeof lib.error, "the loaded libpython lacks the Python C API functions the shim uses");
        return;
    }
    __atomic_store_n(&python_seen, py.IsInitialized(), __ATOMIC_RELAXED);
    warnings_as_ok = getenv("ANSFTSMC_WARNINGS_AS_OK") != NULL && strcmp(getenv("ANSFTSMC_WARNINGS_AS_OK"), "1") == 0;
    thread_state_key_made = pthread_key_create(&thread_state_key, thread_exits) == 0;
    gate_fork_handler = pthread_atfork(NULL, NULL, gate_after_fork) == 0;
    if (!dladdr((void *)&load, &info) || info.dli_fname == NULL) {
        snprintf(lib.error, sizeof lib.error, "cannot locate the FMU binary directory");
        return;
    }
    snprintf(path, sizeof path, "%s", info.dli_fname);
    slash = strrchr(path, '/');
    snprintf(slash ? slash + 1 : path, sizeof path - (slash ? (size_t)(slash + 1 - path) : 0),
             "libpythonfmu-export.so");
    lib.handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib.handle == NULL) {
        snprintf(lib.error, sizeof lib.error, "cannot load %s: %s", path, dlerror());
        return;
    }
#define LOAD(name) lib.name = (name##TYPE *)dlsym(lib.handle, #name);
    FMI2_FUNCTIONS(LOAD)
#undef LOAD
    if (lib.fmi2Instantiate == NULL || lib.fmi2DoStep == NULL) {
        snprintf(lib.error, sizeof lib.error, "%s does not export the FMI 2.0 functions", path);
        dlclose(lib.handle);
        lib.handle = NULL;
        return;
    }
    snprintf(lib.path, sizeof lib.path, "%s", path);
    lib.finalize = (void (*)(void))dlsym(lib.handle, "finalizePythonInterpreter");
    if (lib.finalize != NULL) atexit(release_at_exit);
}

/* When the host unloads this shim, unload pythonfmu's library too, as the host would without it. */
__attribute__((destructor)) static void unload(void) {
    Range *range;
    Kept *own = NULL, *k;
    int running = python_running();
    __atomic_store_n(&unloaded, 1, __ATOMIC_RELEASE); /* calls from later destructors are refused */
    if (thread_state_key_made) {
        /* No destructor of this library may run once it is unmapped.  The thread states this
           shim made for threads still running stay theirs (Python deletes them at finalisation). */
        own = (Kept *)pthread_getspecific(thread_state_key);
        pthread_setspecific(thread_state_key, NULL);
        pthread_key_delete(thread_state_key);
        thread_state_key_made = 0;
    }
    pthread_mutex_lock(&pool_lock);
    while ((range = handle_range) != NULL) {
        handle_range = range->previous;
        munmap(range->base, HANDLE_RANGE);
        free(range);
    }
    pthread_mutex_unlock(&pool_lock);
    if (running) {
        if (own != NULL && py.GILState_GetThisThreadState() == own->thread_state) {
            py.Eval_RestoreThread(own->thread_state);
            py.GILState_Release(PYGILSTATE_UNLOCKED); /* its last reference: deleted, GIL released */
        }
        delete_exited();
    }
    free(own);
    while ((k = exited) != NULL) { /* (only if Python is not running: they went with it) */
        exited = k->next;
        free(k);
    }
    /* at process exit, after Python has finalised, there is nothing left to release safely */
    if (!running) return;
    while (pool != NULL) {
        struct Shim *s = pool;
        pool = s->next_free;
        if (lib.handle != NULL) lib.fmi2FreeInstance(s->inner);
        free(s->pool_key);
        free(s->instance_name);
        free(s);
    }
    if (lib.handle == NULL) return;
    /* pythonfmu's library may stay loaded after dlclose (the first copy in a process cannot be
     * unloaded, see above), and then its static destructors run at exit: release its PyState first */
    if (lib.finalize != NULL) {
        if (lib.host_python) {
            lib.finalize();
        } else if (dlopen(lib.path, RTLD_NOW | RTLD_NOLOAD) != NULL) {
            /* this handle is never closed, so that the function stays mapped until exit; it takes
             * no argument (the one __cxa_atexit passes is ignored, as the x86-64 and AArch64
             * calling conventions allow), and no DSO handle ties it to this shim */
            __cxa_atexit((void (*)(void *))lib.finalize, NULL, NULL);
        }
    }
    dlclose(lib.handle);
    lib.handle = NULL;
}

static int wanted(const Shim *s, fmi2Status status, fmi2String category) {
    size_t i;
    if (status != fmi2OK) return 1;  /* warnings and errors are always reported */
    if (!s->logging_on) return 0;
    if (s->n_categories == 0) return 1;
    for (i = 0; i < s->n_categories; i++)
        if (category && strcmp(category, s->categories[i]) == 0) return 1;
    return 0;
}

/* pythonfmu passes every message as the format and no arguments after it (Fmi2Logger::debugLog),
   so a '%' in it is text, not a conversion: FmuSlave.log writes '%' as "%%", but pythonfmu's own
   reports of an exception (its repr, a path) are not escaped, and formatting them would read
   arguments that were never passed.  Copy the message, "%%" read as '%'. */
static void message_text(const char *message, char *text, size_t size) {
    size_t n = 0;
    for (; message != NULL && *message != '\0' && n + 1 < size; message++) {
        if (message[0] == '%' && message[1] == '%') message++;
        text[n++] = *message;
    }
    text[n] = '\0';
}

static void shim_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Shim *s = (Shim *)env;
    char text[16384];
    int from_model = category && (strcmp(category, "logStatusError") == 0 ||
                                  strcmp(category, "logStatusWarning") == 0);
    if (from_model) {
        if (status == fmi2Error) s->error_logged = 1;
        if (status > s->worst_logged) s->worst_logged = status;
    } else if (status == fmi2Fatal && s->error_logged) {
        return;  /* pythonfmu's report of the exception the model raised after logging it */
    }
    if (!wanted(s, status, category) || s->host.logger == NULL) return;
    message_text(message, text, sizeof text);
    (void)name;  /* a pooled inner instance still has the name it was first made with */
    s->host.logger(s->host.componentEnvironment, s->instance_name, status, category, "%s", text);
}

static void begin(Shim *s) {
    s->error_logged = 0;
    s->worst_logged = fmi2OK;
}

static fmi2Status finish(Shim *s, fmi2Status status) {
    if (status == fmi2Fatal && s->error_logged) status = fmi2Error;
    if (s->worst_logged == fmi2Warning && status == fmi2OK && !warnings_as_ok) status = fmi2Warning;
    if (s->worst_logged == fmi2Error && status < fmi2Error) status = fmi2Error;
    s->error_logged = 0;
    s->worst_logged = fmi2OK;
    return status;
}

/* A call refused because Python no longer runs: Py_IsInitialized() is 0 from the start of
   Py_FinalizeEx's teardown (after atexit handlers), so this covers objects freed during the
   teardown (a libcosim execution left to the garbage collector) as well as calls after it
   (OMSimulator's static destructors).  Logged to the instance's logger, which FMI says stays
   valid while the instance lives; a host whose logger is Python code cannot expect it to run
   then anyway. */
#define PYTHON_GONE "%s: refused, the Python interpreter of this FMU has been finalised"

static void log_python_gone(const fmi2CallbackFunctions *host, fmi2String instance_name, const char *function) {
    if (host != NULL && host->logger != NULL)
        host->logger(host->componentEnvironment, instance_name, fmi2Error, "logStatusError", PYTHON_GONE,
                     function);
}

/* the live Shim of c, ready for a call into pythonfmu; NULL: refuse the call with fmi2Error */
static Shim *enter(fmi2Component c, const char *function) {
    Shim *s = find_live(c, 0);
    if (s == NULL) return NULL; /* freed, foreign or NULL handle: nothing to log to */
    if (!python_running()) {
        log_python_gone(&s->host, s->instance_name, function);
        return NULL;
    }
    keep_thread_state();
    if (!__atomic_load_n(&gate_looked_up, __ATOMIC_RELAXED)) look_up_gate();
    begin(s);
    return s;
}

/* forward a call with the instance's inner handle (and the arguments after it, if any) */
#define FORWARD(name, c, ...) \
    do { \
        fmi2Status status_; \
        int gated_; \
        Shim *s_ = enter(c, #name); \
        if (s_ == NULL) return fmi2Error; \
        gated_ = gate_enter(); \
        status_ = lib.name(s_->inner, ##__VA_ARGS__); \
        gate_leave(gated_); \
        return finish(s_, status_); \
    } while (0)

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static char *make_key(fmi2Type fmuType, fmi2String guid, fmi2String resources) {
    size_t n = strlen(guid ? guid : "") + strlen(resources ? resources : "") + 16;
    char *key = (char *)malloc(n);
    if (key != NULL) snprintf(key, n, "%d|%s|%s", (int)fmuType, guid ? guid : "", resources ? resources : "");
    return key;
}

static Shim *take_pooled(const char *key) {
    Shim **link, *s = NULL;
    pthread_mutex_lock(&pool_lock);
    for (link = &pool; *link != NULL; link = &(*link)->next_free) {
        if (strcmp((*link)->pool_key, key) == 0) {
            s = *link;
            *link = s->next_free;
            s->next_free = NULL;
            s->state = SHIM_DEAD; /* until make_live */
            break;
        }
    }
    pthread_mutex_unlock(&pool_lock);
    return s;
}

static void put_in_pool(Shim *s) {
    pthread_mutex_lock(&pool_lock);
    if (s->state == SHIM_DEAD) { /* taken out of the table just now, and in no list */
        s->state = SHIM_POOLED;
        s->next_free = pool;
        pool = s;
    }
    pthread_mutex_unlock(&pool_lock);
}


/*
 * fmi2Instantiate's arguments, checked before pythonfmu sees them: pythonfmu 0.7 crashes the host
 * (a segfault, or an abort from std::string) on a NULL name or resource location, and on any
 * resource location it cannot read -- it strips "file://" and decodes "%20" only, so correct
 * URIs such as file:/dir, file://localhost/dir and any other percent-encoded character (#, é)
 * send it to a folder that does not exist.  The shim reads the URI itself (RFC 8089: file:,
 * an empty or "localhost" authority, an absolute path, every %XX decoded), checks that the
 * folder holds pythonfmu's slavemodule.txt, and passes pythonfmu "file://" + that path.
 */
static int hex_digit(char c) {
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* ``path`` holds pythonfmu's slavemodule.txt, naming this FMU's model script (SHIM_MODULE, compiled
   in by ansftsmc/build.py), and that script: pythonfmu reads the first line of slavemodule.txt and
   imports <line>.py from the folder; without the script it crashes the host, and another FMU's
   resources would make this FMU, under its own GUID, the other FMU's model */
static int is_resources_folder(const char *path) {
    char check[4400], module[256];   /* a path (< 4096), "/", a module name, ".py" */
    FILE *f;
    snprintf(check, sizeof check, "%s/slavemodule.txt", path);
    if ((f = fopen(check, "r")) == NULL) return 0;
    if (fgets(module, sizeof module, f) == NULL) module[0] = '\0';
    fclose(f);
    module[strcspn(module, "\n")] = '\0';
#ifdef SHIM_MODULE
    if (strcmp(module, SHIM_MODULE) != 0) return 0;
#endif
    if (module[0] == '\0' || strchr(module, '/') != NULL) return 0;
    snprintf(check, sizeof check, "%s/%s.py", path, module);
    if ((f = fopen(check, "r")) == NULL) return 0;
    fclose(f);
    return 1;
}

/* ``from`` to ``to`` (of size ``size``), every %XX decoded if ``decode`` (a '%' not followed by two
   hex digits is kept: a host that encoded the spaces only), trailing slashes dropped; 0 if an
   escape decodes to NUL or the path is too long */
static int copy_path(const char *from, char *to, size_t size, int decode) {
    size_t n = 0;
    for (; *from != '\0'; from++) {
        char c = *from;
        if (decode && c == '%') {
            int high = hex_digit(from[1]), low = high < 0 ? -1 : hex_digit(from[2]);
            if (high == 0 && low == 0) return 0;
            if (low >= 0) {
                c = (char)(high * 16 + low);
                from += 2;
            }
        }
        if (n + 1 >= size) return 0;
        to[n++] = c;
    }
    while (n > 1 && to[n - 1] == '/') n--;
    to[n] = '\0';
    return 1;
}

/* the local folder of the file URI ``uri`` in ``path``; 0 with the reason in ``why`` if there is none.
   The path is percent-decoded; a host that did not encode it (a '#', a '%' in a folder name) is
   served too: the path as written is tried when the decoded one is not the FMU's resources folder. */
static int resources_folder(const char *uri, char *path, size_t size, char *why, size_t why_size) {
    const char *p;
    if (uri == NULL) {
        snprintf(why, why_size, "fmuResourceLocation is NULL; it must be the file URI of the FMU's resources folder");
        return 0;
    }
    if (strncasecmp(uri, "file:", 5) != 0) {
        snprintf(why, why_size, "fmuResourceLocation \"%.300s\" is not a file URI (file:///path/to/resources)", uri);
        return 0;
    }
    p = uri + 5;
    if (p[0] == '/' && p[1] == '/') {   /* an authority: empty or localhost only */
        const char *end = strchr(p + 2, '/');
        size_t length = end ? (size_t)(end - (p + 2)) : strlen(p + 2);
        if (length != 0 && !(length == 9 && strncasecmp(p + 2, "localhost", 9) == 0)) {
            snprintf(why, why_size, "fmuResourceLocation \"%.300s\" names host \"%.*s\": only local files can be read",
                     uri, (int)(length > 100 ? 100 : length), p + 2);
            return 0;
        }
        p += 2 + length;
    }
    if (*p != '/') {
        snprintf(why, why_size, "fmuResourceLocation \"%.300s\" has no absolute path", uri);
        return 0;
    }
    if (!(copy_path(p, path, size, 1) && is_resources_folder(path)) &&
        !(copy_path(p, path, size, 0) && is_resources_folder(path))) {
        if (!copy_path(p, path, size, 1)) copy_path(p, path, size, 0);
        snprintf(why, why_size, "fmuResourceLocation \"%.300s\": %.300s is not this FMU's resources folder (no"
                 " slavemodule.txt naming its model script, or no script)", uri, path);
        return 0;
    }
    if (strstr(path, "%20") != NULL) {  /* pythonfmu would read it as a space */
        snprintf(why, why_size, "the resources folder \"%.300s\" has \"%%20\" in its name, which pythonfmu cannot read",
                 path);
        return 0;
    }
    return 1;
}

/* the reason fmi2Instantiate's arguments cannot be passed on, or NULL; the resources' URI for
   pythonfmu in ``location`` */
static const char *bad_arguments(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                 fmi2String fmuResourceLocation, char *location, size_t size, char *why,
                                 size_t why_size) {
    char path[4096];
    if (instanceName == NULL || instanceName[0] == '\0') return "instanceName is NULL or empty";
    if (fmuType != fmi2CoSimulation) return "fmuType must be fmi2CoSimulation: this FMU has no Model Exchange interface";
#ifdef SHIM_GUID
    if (fmuGUID == NULL || strcmp(fmuGUID, SHIM_GUID) != 0) {
        snprintf(why, why_size, "fmuGUID \"%.100s\" is not this FMU's \"%s\" (a modelDescription.xml of another build?)",
                 fmuGUID ? fmuGUID : "(NULL)", SHIM_GUID);
        return why;
    }
#else
    (void)fmuGUID;
#endif
    if (!resources_folder(fmuResourceLocation, path, sizeof path, why, why_size)) return why;
    snprintf(location, size, "file://%s", path);
    return NULL;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Shim *s;
    char *key, location[4200], why[1024];
    const char *bad;
    fmi2Component handle;
    if (__atomic_load_n(&unloaded, __ATOMIC_ACQUIRE)) return NULL;
    pthread_once(&load_once, load);
    if (lib.handle == NULL) {
        if (functions && functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Fatal, "logStatusFatal",
                              "%s", lib.error);
        return NULL;
    }
    if (functions == NULL) return NULL;
    bad = bad_arguments(instanceName, fmuType, fmuGUID, fmuResourceLocation, location, sizeof location, why,
                        sizeof why);
    if (bad != NULL) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName ? instanceName : "", fmi2Error,
                              "logStatusError", "fmi2Instantiate: %s", bad);
        return NULL;
    }
    if (python_running()) {
        __atomic_store_n(&python_seen, 1, __ATOMIC_RELAXED);
        keep_thread_state();
    } else if (__atomic_load_n(&python_seen, __ATOMIC_RELAXED) || (py.IsFinalizing && py.IsFinalizing())) {
        /* (if Python never ran in this process, pythonfmu initialises it now) */
        log_python_gone(functions, instanceName, "fmi2Instantiate");
        return NULL;
    }
    key = make_key(fmuType, fmuGUID, location);
    if (key == NULL) return NULL;
    s = take_pooled(key);
    if (s != NULL) {
        free(key);
        free(s->instance_name);
        s->instance_name = strdup(instanceName);
        s->host = *functions;
        s->own.allocateMemory = functions->allocateMemory;
        s->own.freeMemory = functions->freeMemory;
        s->own.stepFinished = functions->stepFinished;
        s->logging_on = loggingOn ? 1 : 0;
    } else {
        s = (Shim *)calloc(1, sizeof(Shim));
        if (s == NULL) {
            free(key);
            return NULL;
        }
        s->state = SHIM_DEAD;
        s->pool_key = key;
        s->instance_name = strdup(instanceName);
        s->host = *functions;
        s->own = *functions;
        s->own.logger = shim_logger;
        s->own.componentEnvironment = s;
        s->logging_on = loggingOn ? 1 : 0;
        /* the inner library drops every message when logging is off: keep it on and filter here */
        s->inner = lib.fmi2Instantiate(instanceName, fmuType, fmuGUID, location, &s->own, visible, fmi2True);
        if (s->inner == NULL) {
            free(s->pool_key);
            free(s->instance_name);
            free(s);
            return NULL;
        }
        __atomic_store_n(&python_seen, 1, __ATOMIC_RELAXED);
    }
    handle = make_live(s);
    if (handle == NULL) { /* no address space for a handle: keep the instance for later */
        if (functions->logger != NULL)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logStatusError",
                              "fmi2Instantiate: out of address space for a new handle");
        s->host.logger = NULL;
        s->logging_on = 0;
        put_in_pool(s);
    }
    return handle;
}

static void clear_categories(Shim *s) {
    size_t i;
    for (i = 0; i < s->n_categories; i++) free(s->categories[i]);
    free(s->categories);
    s->categories = NULL;
    s->n_categories = 0;
}

void fmi2FreeInstance(fmi2Component c) {
    Shim *s = find_live(c, 1); /* from here on, c is an unknown handle */
    if (s == NULL) return;     /* freed already, foreign, NULL */
    if (!python_running()) {
        /* its Python objects went (or are going) with the interpreter: nothing to free or reuse */
        log_python_gone(&s->host, s->instance_name, "fmi2FreeInstance");
        s->host.logger = NULL;
        return;
    }
    keep_thread_state();
    clear_categories(s);
    /* reset and keep for the next fmi2Instantiate of this FMU */
    s->logging_on = 0;
    s->host.logger = NULL;
    begin(s);
    if (lib.fmi2Reset(s->inner) == fmi2OK) {
        put_in_pool(s);
        return;
    }
    /* Not reset: pythonfmu has released the instance's Python objects after the exception and
       would release them again in its fmi2FreeInstance (a crash).  Leave the instance be. */
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Shim *s = find_live(c, 0);
    size_t i;
    if (s == NULL) return fmi2Error;
    clear_categories(s);
    s->logging_on = loggingOn ? 1 : 0;
    if (nCategories > 0 && categories != NULL) {
        s->categories = (char **)calloc(nCategories, sizeof(char *));
        if (s->categories == NULL) return fmi2Error;
        for (i = 0; i < nCategories; i++) s->categories[i] = strdup(categories[i] ? categories[i] : "");
        s->n_categories = nCategories;
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    FORWARD(fmi2SetupExperiment, c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime);
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { FORWARD(fmi2EnterInitializationMode, c); }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { FORWARD(fmi2ExitInitializationMode, c); }
fmi2Status fmi2Terminate(fmi2Component c) { FORWARD(fmi2Terminate, c); }
fmi2Status fmi2Reset(fmi2Component c) { FORWARD(fmi2Reset, c); }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    FORWARD(fmi2GetReal, c, vr, nvr, value);
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    FORWARD(fmi2GetInteger, c, vr, nvr, value);
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    FORWARD(fmi2GetBoolean, c, vr, nvr, value);
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    FORWARD(fmi2GetString, c, vr, nvr, value);
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    FORWARD(fmi2SetReal, c, vr, nvr, value);
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    FORWARD(fmi2SetInteger, c, vr, nvr, value);
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    FORWARD(fmi2SetBoolean, c, vr, nvr, value);
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    FORWARD(fmi2SetString, c, vr, nvr, value);
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) { FORWARD(fmi2GetFMUstate, c, state); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) { FORWARD(fmi2SetFMUstate, c, state); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) { FORWARD(fmi2FreeFMUstate, c, state); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    FORWARD(fmi2SerializedFMUstateSize, c, state, size);
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    FORWARD(fmi2SerializeFMUstate, c, state, bytes, size);
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    FORWARD(fmi2DeSerializeFMUstate, c, bytes, size, state);
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    FORWARD(fmi2GetDirectionalDerivative, c, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown);
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    FORWARD(fmi2SetRealInputDerivatives, c, vr, nvr, order, value);
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    FORWARD(fmi2GetRealOutputDerivatives, c, vr, nvr, order, value);
}
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    FORWARD(fmi2DoStep, c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint);
}
fmi2Status fmi2CancelStep(fmi2Component c) { FORWARD(fmi2CancelStep, c); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    FORWARD(fmi2GetStatus, c, s, value);
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    FORWARD(fmi2GetRealStatus, c, s, value);
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    FORWARD(fmi2GetIntegerStatus, c, s, value);
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    FORWARD(fmi2GetBooleanStatus, c, s, value);
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    FORWARD(fmi2GetStringStatus, c, s, value);
}
