/*
 * fmi2_guard.c - FMI 2.0 co-simulation "guard" placed in front of pythonfmu's binary.
 *
 * pythonfmu 0.7's library only reports fmi2OK, fmi2Discard or fmi2Fatal, and it
 * hands every Python exception to the host as fmi2Fatal with a message that just
 * says "unknown error".  This library is installed as the FMU's
 * binaries/linux64/<modelIdentifier>.so; it loads pythonfmu's library (shipped
 * beside it under the name GUARD_INNER_LIBRARY) and forwards every FMI call, but:
 *
 *  - a call during which the model logged an fmi2Error/fmi2Fatal message returns
 *    fmi2Error even if pythonfmu said OK (the model rejects bad input by logging);
 *  - a Python exception raised right after the model logged an fmi2Error returns
 *    fmi2Error instead of fmi2Fatal, and pythonfmu's uninformative follow-up
 *    message is dropped; an exception without such a message stays fmi2Fatal;
 *  - unknown or already freed component pointers are rejected without touching
 *    memory (fmi2FreeInstance twice is a no-op);
 *  - an instance whose Python object pythonfmu has already torn down (after any
 *    exception) is never called again: see the comment on Wrapper.dead.
 *  - the host's loggingOn/fmi2SetDebugLogging only filters fmi2OK messages;
 *    everything else always reaches the host (pythonfmu itself would drop all
 *    messages, errors included, with logging off);
 *  - fmi2SetReal and fmi2GetReal on the model's Real inputs and outputs are served
 *    from a store the model shares with the guard, without calling Python (see
 *    "shared Real store" below); anything else, and every value the model would
 *    refuse, still goes to the model.
 *
 * Build (see dynplat_fmu/build/guard.py):
 *   cc -shared -fPIC -O2 -fvisibility=hidden -DGUARD_INNER_LIBRARY='"X.so"' \
 *      fmi2_guard.c -ldl -lpthread
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUARD_INNER_LIBRARY
#error "define GUARD_INNER_LIBRARY as the file name of pythonfmu's library, e.g. -DGUARD_INNER_LIBRARY='\"Model_pythonfmu.so\"'"
#endif

/* ---- FMI 2.0 types (fmi2TypesPlatform.h / fmi2FunctionTypes.h, "default" platform) ---- */

typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;

#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String instanceName, fmi2Status,
                                   fmi2String category, fmi2String message, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

/* The standard header declares the members const; that changes nothing in the
 * layout and would only get in the way of copying the struct. */
typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocateMemory;
    fmi2CallbackFreeMemory freeMemory;
    fmi2StepFinished stepFinished;
    fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

/* ---- exported FMI 2.0 API ---- */

#define FMI2_EXPORT __attribute__((visibility("default")))
#define VR const fmi2ValueReference vr[], size_t nvr

FMI2_EXPORT const char *fmi2GetTypesPlatform(void);
FMI2_EXPORT const char *fmi2GetVersion(void);
FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                                           const fmi2String categories[]);
FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                          fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn);
FMI2_EXPORT void fmi2FreeInstance(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                           fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime);
FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, VR, fmi2Real value[]);
FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, VR, fmi2Integer value[]);
FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, VR, fmi2Boolean value[]);
FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, VR, fmi2String value[]);
FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, VR, const fmi2Real value[]);
FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, VR, const fmi2Integer value[]);
FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, VR, const fmi2Boolean value[]);
FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, VR, const fmi2String value[]);
FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state);
FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state);
FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state);
FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size);
FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size);
FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                               fmi2FMUstate *state);
FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]);
FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, VR, const fmi2Integer order[],
                                                   const fmi2Real value[]);
FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, VR, const fmi2Integer order[],
                                                    fmi2Real value[]);
FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint);
FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c);
FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value);
FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value);
FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value);
FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value);
FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value);

/* ---- pythonfmu's library ---- */

/* Every function the guard forwards; the inner table is declared with the guard's own prototypes. */
#define INNER_FUNCTIONS(X)                                                                          \
    X(Instantiate) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode)                    \
    X(ExitInitializationMode) X(Terminate) X(Reset) X(GetReal) X(GetInteger) X(GetBoolean)          \
    X(GetString) X(SetReal) X(SetInteger) X(SetBoolean) X(SetString) X(GetFMUstate) X(SetFMUstate)  \
    X(FreeFMUstate) X(SerializedFMUstateSize) X(SerializeFMUstate) X(DeSerializeFMUstate)           \
    X(GetDirectionalDerivative) X(SetRealInputDerivatives) X(GetRealOutputDerivatives) X(DoStep)    \
    X(CancelStep) X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus)             \
    X(GetStringStatus)

#define DECLARE_POINTER(name) __typeof__(fmi2##name) *name;
static struct { INNER_FUNCTIONS(DECLARE_POINTER) } inner;

static char guard_directory[PATH_MAX];
static pthread_once_t inner_once = PTHREAD_ONCE_INIT;
static int inner_loaded;
static char inner_error[PATH_MAX + 256];

/*
 * Resolved at load time, not at first fmi2Instantiate: dladdr reports the path
 * the host passed to dlopen, and a relative one would be resolved against a
 * working directory the host may have changed in between (fmpy chdirs around
 * its dlopen).
 */
__attribute__((constructor)) static void remember_guard_directory(void)
{
    Dl_info info;
    char resolved[PATH_MAX];
    if (!dladdr((void *)&remember_guard_directory, &info) || !info.dli_fname) return;
    const char *path = realpath(info.dli_fname, resolved) ? resolved : info.dli_fname;
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(guard_directory, sizeof guard_directory, ".");
    else
        snprintf(guard_directory, sizeof guard_directory, "%.*s", (int)(slash - path), path);
}

/*
 * pythonfmu 0.7 keeps its interpreter state in a global std::shared_ptr and also resets
 * it from an ELF destructor. At process exit the C++ static destructor runs first and
 * frees the state, then the ELF destructor resets the destroyed pointer again: a double
 * free that corrupts the heap (measured: about one exit in ten aborted with "corrupted
 * double-linked list", valgrind shows the read of the freed block). Releasing the state
 * once through pythonfmu's own finalizePythonInterpreter from an atexit handler that
 * runs before that static destructor (registered later, so called earlier) leaves both
 * later resets with a null pointer, which is harmless.
 */
static void (*inner_finalize)(void);

static void release_python_state(void)
{
    inner_finalize();
}

/*
 * pythonfmu 0.7 starts the embedded interpreter on a worker thread of its own and ends it
 * there with Py_Finalize when its library state is released at process exit. SciPy's
 * extension modules (scipy._lib._uarray among them) do not survive Py_Finalize: it reads
 * memory they freed, and a C host died with SIGSEGV at exit in about a quarter of its runs
 * (nine in ten for FMUs that import scipy.integrate). pythonfmu skips both Py_Initialize and
 * Py_Finalize when the interpreter is already running, as it is in a Python host. So in a
 * host without Python the guard starts the interpreter itself, before pythonfmu's library is
 * loaded, and never ends it: the process exits with the interpreter still alive, as a Python
 * host's threads do. Python's own signal handlers are not installed (the host keeps SIGINT).
 * The symbols come from the libpython the host has loaded (LD_PRELOAD, see `dynplat env`);
 * when there is none, loading pythonfmu's library fails below and says so.
 */
static void start_interpreter(void)
{
    int (*is_initialized)(void) = (int (*)(void))dlsym(RTLD_DEFAULT, "Py_IsInitialized");
    void (*initialize_ex)(int) = (void (*)(int))dlsym(RTLD_DEFAULT, "Py_InitializeEx");
    void *(*save_thread)(void) = (void *(*)(void))dlsym(RTLD_DEFAULT, "PyEval_SaveThread");
    if (!is_initialized || !initialize_ex || !save_thread || is_initialized()) return;
    initialize_ex(0);
    save_thread(); /* release the GIL: pythonfmu takes it with PyGILState_Ensure on every call */
}

static void load_inner(void)
{
    char path[PATH_MAX];
    if (!guard_directory[0]) {
        snprintf(inner_error, sizeof inner_error, "fmi2_guard: cannot determine the directory of the guard library");
        return;
    }
    if (snprintf(path, sizeof path, "%s/%s", guard_directory, GUARD_INNER_LIBRARY) >= (int)sizeof path) {
        snprintf(inner_error, sizeof inner_error, "fmi2_guard: path of %s is too long", GUARD_INNER_LIBRARY);
        return;
    }
    start_interpreter();
    /* RTLD_LOCAL: the inner exports the same fmi2* names as the guard and must not
     * interpose them for anything else in the process. */
    void *handle = dlopen(path, RTLD_LOCAL | RTLD_NOW);
    if (!handle) {
        snprintf(inner_error, sizeof inner_error, "fmi2_guard: cannot load %s: %s", path, dlerror());
        return;
    }
#define LOAD_POINTER(name)                                                                             \
    if (!(inner.name = (__typeof__(inner.name))dlsym(handle, "fmi2" #name))) {                         \
        snprintf(inner_error, sizeof inner_error, "fmi2_guard: %s does not export fmi2" #name, path);  \
        return;                                                                                        \
    }
    INNER_FUNCTIONS(LOAD_POINTER)
    inner_finalize = (void (*)(void))dlsym(handle, "finalizePythonInterpreter");
    if (inner_finalize) atexit(release_python_state);
    /* The handle is never closed: pythonfmu's library owns the embedded interpreter
     * state and cannot be unloaded while the process lives. */
    inner_loaded = 1;
}

/* ---- instance wrapper and registry ---- */

#define GUARD_MAGIC 0x47464932u /* arbitrary tag ("GFI2") */
#define PY_FATAL_PREFIX "Fatal py exception encountered"

typedef struct Wrapper {
    unsigned magic;
    struct Wrapper *next; /* registry link */
    fmi2Component inner;
    fmi2CallbackFunctions host;           /* copy of the host's callbacks */
    fmi2CallbackFunctions inner_callbacks; /* handed to pythonfmu, which keeps a pointer to it */
    int logging_on;                       /* host's wish; the inner always logs everything */
    char **categories;                    /* host's fmi2SetDebugLogging filter for OK messages */
    size_t n_categories;
    /* Worst status logged during the current call (reset by begin_call), not
     * counting pythonfmu's own "Fatal py exception" message. */
    fmi2Status worst_logged;
    /* pythonfmu releases the Python objects of an instance as soon as any Python
     * call raises, without clearing its pointers, so every later call into that
     * instance - fmi2Reset and fmi2FreeInstance included - is a use-after-free
     * (measured: fmi2FreeInstance after a raising fmi2DoStep segfaults the host).
     * A dead inner instance is therefore never called again and never freed. */
    int dead;
    /* Kept to create a replacement instance for fmi2Reset/fmi2SetFMUstate after death. */
    char *instance_name, *guid, *resource_location;
    fmi2Type fmu_type;
    fmi2Boolean visible;
    /* The model's shared Real store, empty (n_in = n_out = 0) until it attaches one. */
    struct {
        double *inputs;             /* value references vr_in .. vr_in + n_in - 1 */
        const double *lo, *hi;      /* the inputs' accepted range, -inf/+inf when unbounded */
        size_t n_in;
        fmi2ValueReference vr_in;
        const double *outputs;      /* value references vr_out .. vr_out + n_out - 1 */
        size_t n_out;
        fmi2ValueReference vr_out;
    } shared;
} Wrapper;

static pthread_mutex_t registry_lock = PTHREAD_MUTEX_INITIALIZER;
static Wrapper *registry;

static void registry_add(Wrapper *w)
{
    pthread_mutex_lock(&registry_lock);
    w->next = registry;
    registry = w;
    pthread_mutex_unlock(&registry_lock);
}

/* Compares addresses only, so a stale or foreign pointer is never dereferenced. */
static Wrapper *registry_find(fmi2Component c, int unlink)
{
    Wrapper *found = NULL;
    pthread_mutex_lock(&registry_lock);
    for (Wrapper **link = &registry; *link; link = &(*link)->next) {
        if ((void *)*link == c) {
            found = *link;
            if (unlink) *link = found->next;
            break;
        }
    }
    pthread_mutex_unlock(&registry_lock);
    return found && found->magic == GUARD_MAGIC ? found : NULL;
}

static void free_categories(Wrapper *w)
{
    for (size_t i = 0; i < w->n_categories; i++) free(w->categories[i]);
    free(w->categories);
    w->categories = NULL;
    w->n_categories = 0;
}

/* Drops the model's shared Real store (see "shared Real store" below). */
static void forget_shared(Wrapper *w) { memset(&w->shared, 0, sizeof w->shared); }

static void destroy_wrapper(Wrapper *w)
{
    w->magic = 0;
    free_categories(w);
    free(w->instance_name);
    free(w->guid);
    free(w->resource_location);
    free(w);
}

/* ---- logging ---- */

/*
 * Host loggers treat the message as a printf format, but pythonfmu passes the
 * Python text as the format with no arguments; a '%' in it would make the host
 * read arguments that do not exist (fmpy's proxy crashes on "%n").  Doubling
 * '%' is right for formatting hosts; hosts that print the message as is see
 * "%%", and messages without '%' pass unchanged to both.
 */
static void host_log(const fmi2CallbackFunctions *host, fmi2String instance, fmi2Status status,
                     fmi2String category, fmi2String message)
{
    if (!host->logger) return;
    if (!message) message = "";
    size_t percents = 0;
    for (const char *p = message; *p; p++) percents += *p == '%';
    if (!percents) {
        host->logger(host->componentEnvironment, instance, status, category, message);
        return;
    }
    char *escaped = malloc(strlen(message) + percents + 1);
    if (!escaped) {
        host->logger(host->componentEnvironment, instance, status, category, "%s", message);
        return;
    }
    char *out = escaped;
    for (const char *p = message; *p; p++) {
        *out++ = *p;
        if (*p == '%') *out++ = '%';
    }
    *out = '\0';
    host->logger(host->componentEnvironment, instance, status, category, escaped);
    free(escaped);
}

__attribute__((format(printf, 3, 4))) static void guard_error(Wrapper *w, const char *function, const char *format, ...)
{
    char text[1024];
    int used = snprintf(text, sizeof text, "%.64s: ", function);
    va_list args;
    va_start(args, format);
    vsnprintf(text + used, sizeof text - (size_t)used, format, args);
    va_end(args);
    host_log(&w->host, w->instance_name, fmi2Error, "logStatusError", text);
}

static int category_enabled(const Wrapper *w, fmi2String category)
{
    if (!w->n_categories) return 1;
    for (size_t i = 0; i < w->n_categories; i++)
        if (category && strcmp(category, w->categories[i]) == 0) return 1;
    return 0;
}

/* The logger pythonfmu sees.  pythonfmu never passes format arguments, so the
 * variadic part is ignored and the message is taken literally. */
static void guard_logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                         fmi2String message, ...)
{
    Wrapper *w = env;
    int pythonfmu_fatal = status == fmi2Fatal && message && strncmp(message, PY_FATAL_PREFIX, strlen(PY_FATAL_PREFIX)) == 0;
    if (pythonfmu_fatal) {
        /* The model logged why it gave up and then raised on purpose; pythonfmu's
         * "... unknown error" follow-up only obscures that. */
        if (w->worst_logged == fmi2Error) return;
    } else if (status > w->worst_logged && status <= fmi2Fatal) {
        w->worst_logged = status;
    }
    if (status == fmi2OK && !(w->logging_on && category_enabled(w, category))) return;
    host_log(&w->host, instance, status, category, message);
}

static void guard_step_finished(fmi2ComponentEnvironment env, fmi2Status status)
{
    Wrapper *w = env;
    w->host.stepFinished(w->host.componentEnvironment, status);
}

/* ---- call bracketing ---- */

static void begin_call(Wrapper *w) { w->worst_logged = fmi2OK; }

static fmi2Status end_call(Wrapper *w, fmi2Status status)
{
    if (status == fmi2Fatal) {
        w->dead = 1;
        forget_shared(w);
        /* The model logged an error and then raised on purpose: a model error, not a crash. */
        return w->worst_logged == fmi2Error ? fmi2Error : fmi2Fatal;
    }
    if (w->worst_logged >= fmi2Error && status < fmi2Error) return fmi2Error;
    return status;
}

/* ---- shared Real store ----
 *
 * Every FMI call into pythonfmu builds Python lists and calls a Python method
 * (about 2 us for an fmi2SetReal of a few values); a master makes two such calls per
 * FMU per communication step only to move doubles.  So a model may share its Real
 * inputs and Real outputs with the guard: during fmi2ExitInitializationMode it calls
 * dynplat_guard_share() (through ctypes) with arrays it owns and keeps alive, reads
 * its inputs from them when it steps and writes its outputs to them whenever they
 * change.  fmi2SetReal then stores in C when every reference is a shared input and
 * every value is finite and within the input's range; fmi2GetReal answers in C when
 * every reference is shared.  Any other call goes to the model as before, so what it
 * refuses and reports is unchanged.  The store is forgotten whenever the Python
 * object behind it may go away: fmi2Reset, a replacement instance, fmi2FreeInstance,
 * and a failed call (dead instance).
 */

static __thread Wrapper *sharing; /* the instance in fmi2ExitInitializationMode on this thread */

FMI2_EXPORT int dynplat_guard_share(double *inputs, const double *lo, const double *hi, size_t n_in,
                                    fmi2ValueReference vr_in, const double *outputs, size_t n_out,
                                    fmi2ValueReference vr_out);

/* Returns 1 when the store was taken (only inside the model's fmi2ExitInitializationMode). */
int dynplat_guard_share(double *inputs, const double *lo, const double *hi, size_t n_in, fmi2ValueReference vr_in,
                        const double *outputs, size_t n_out, fmi2ValueReference vr_out)
{
    Wrapper *w = sharing;
    if (!w || (n_in && (!inputs || !lo || !hi)) || (n_out && !outputs)) return 0;
    w->shared.inputs = inputs;
    w->shared.lo = lo;
    w->shared.hi = hi;
    w->shared.n_in = n_in;
    w->shared.vr_in = vr_in;
    w->shared.outputs = outputs;
    w->shared.n_out = n_out;
    w->shared.vr_out = vr_out;
    return 1;
}

/* All or nothing: 1 when every value was stored. */
static int set_shared(Wrapper *w, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    size_t n = w->shared.n_in;
    if (!n || (nvr && (!vr || !value))) return 0;
    for (size_t i = 0; i < nvr; i++) {
        size_t k = (size_t)(vr[i] - w->shared.vr_in); /* wraps around below vr_in */
        double v = value[i];
        if (vr[i] < w->shared.vr_in || k >= n || !__builtin_isfinite(v) || !(v >= w->shared.lo[k]) ||
            !(v <= w->shared.hi[k]))
            return 0;
    }
    for (size_t i = 0; i < nvr; i++) w->shared.inputs[vr[i] - w->shared.vr_in] = value[i];
    return 1;
}

static const double *shared_value(const Wrapper *w, fmi2ValueReference vr)
{
    if (vr >= w->shared.vr_in && vr - w->shared.vr_in < w->shared.n_in) return &w->shared.inputs[vr - w->shared.vr_in];
    if (vr >= w->shared.vr_out && vr - w->shared.vr_out < w->shared.n_out)
        return &w->shared.outputs[vr - w->shared.vr_out];
    return NULL;
}

static int get_shared(Wrapper *w, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    if ((!w->shared.n_in && !w->shared.n_out) || (nvr && (!vr || !value))) return 0;
    for (size_t i = 0; i < nvr; i++)
        if (!shared_value(w, vr[i])) return 0;
    for (size_t i = 0; i < nvr; i++) value[i] = *shared_value(w, vr[i]);
    return 1;
}

/*
 * pythonfmu queues Python log messages and hands them to the logger only at the
 * end of the next Python call; after creating the Python object (fmi2Instantiate,
 * fmi2Reset) there is none.  An empty fmi2GetReal is such a call, so messages
 * from the model's constructor are reported by the call that caused them.
 */
static fmi2Status drain_constructor_log(Wrapper *w)
{
    begin_call(w);
    return end_call(w, inner.GetReal(w->inner, NULL, 0, NULL));
}

/* Creates the inner instance; on failure the wrapper keeps its previous inner. */
static int instantiate_inner(Wrapper *w)
{
    begin_call(w);
    /* loggingOn is always true: with it off pythonfmu drops every message,
     * errors included, and the guard could not see the model's errors. */
    fmi2Component created = inner.Instantiate(w->instance_name, w->fmu_type, w->guid, w->resource_location,
                                              &w->inner_callbacks, w->visible, fmi2True);
    if (!created) return 0;
    fmi2Component previous = w->inner;
    int previous_dead = w->dead;
    forget_shared(w); /* the store belonged to the previous Python object */
    w->inner = created;
    w->dead = 0;
    fmi2Status status = drain_constructor_log(w);
    if (status == fmi2OK || status == fmi2Warning) return 1;
    if (!w->dead) inner.FreeInstance(created);
    w->inner = previous;
    w->dead = previous_dead;
    return 0;
}

enum { REFUSE_IF_DEAD, REVIVE_IF_DEAD, FORWARD_IF_DEAD };

/* Decides what a call on an instance whose inner has died does; 1 = go ahead. */
static int may_proceed(Wrapper *w, const char *function, int policy)
{
    if (!w->dead || policy == FORWARD_IF_DEAD) return 1;
    if (policy == REVIVE_IF_DEAD) {
        /* The FMI 2.0 recovery paths after fmi2Error: a fresh inner instance stands
         * in for the dead one (which is leaked, see Wrapper.dead). */
        if (instantiate_inner(w)) return 1;
        guard_error(w, function, "could not re-create the model instance after its earlier failure");
        return 0;
    }
    guard_error(w, function,
                "the model failed in an earlier call and this instance is unusable; "
                "call fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance");
    return 0;
}

/* ---- FMI 2.0 functions ---- */

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }

static char *duplicate(fmi2String s) { return strdup(s ? s : ""); }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    if (!functions) return NULL; /* nowhere to report anything */
    pthread_once(&inner_once, load_inner);
    if (!inner_loaded) {
        host_log(functions, instanceName, fmi2Fatal, "logStatusFatal", inner_error);
        return NULL;
    }
    if (!instanceName || !fmuResourceLocation) {
        host_log(functions, instanceName, fmi2Error, "logStatusError",
                 "fmi2Instantiate: instanceName and fmuResourceLocation must not be NULL");
        return NULL;
    }
    Wrapper *w = calloc(1, sizeof *w);
    if (!w) return NULL;
    w->host = *functions;
    /* Complete before the inner exists: pythonfmu may log while instantiating. */
    w->inner_callbacks = (fmi2CallbackFunctions){guard_logger, functions->allocateMemory, functions->freeMemory,
                                                 functions->stepFinished ? guard_step_finished : NULL, w};
    w->magic = GUARD_MAGIC;
    w->logging_on = loggingOn != fmi2False;
    w->fmu_type = fmuType;
    w->visible = visible;
    w->instance_name = duplicate(instanceName);
    w->guid = duplicate(fmuGUID);
    w->resource_location = duplicate(fmuResourceLocation);
    if (!w->instance_name || !w->guid || !w->resource_location || !instantiate_inner(w)) {
        destroy_wrapper(w);
        return NULL;
    }
    registry_add(w);
    return w;
}

void fmi2FreeInstance(fmi2Component c)
{
    Wrapper *w = registry_find(c, 1);
    if (!w) return;
    forget_shared(w);
    if (!w->dead) {
        begin_call(w);
        inner.FreeInstance(w->inner); /* may still log: the wrapper stays valid until it returns */
    }
    destroy_wrapper(w);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    Wrapper *w = registry_find(c, 0);
    if (!w) return fmi2Error;
    if (nCategories && !categories) {
        guard_error(w, "fmi2SetDebugLogging", "categories is NULL but nCategories = %zu", nCategories);
        return fmi2Error;
    }
    char **copy = nCategories ? calloc(nCategories, sizeof *copy) : NULL;
    if (nCategories && !copy) return fmi2Error;
    for (size_t i = 0; i < nCategories; i++) {
        if (!(copy[i] = duplicate(categories[i]))) {
            while (i--) free(copy[i]);
            free(copy);
            return fmi2Error;
        }
    }
    /* Not forwarded: the inner must keep logging everything (see instantiate_inner). */
    free_categories(w);
    w->categories = copy;
    w->n_categories = nCategories;
    w->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    Wrapper *w = registry_find(c, 0);
    if (!w) return fmi2Error;
    if (w->dead) return may_proceed(w, "fmi2Reset", REVIVE_IF_DEAD) ? fmi2OK : fmi2Error;
    forget_shared(w); /* Reset replaces the Python object that owns the store */
    begin_call(w);
    fmi2Status status = end_call(w, inner.Reset(w->inner));
    if (status != fmi2OK && status != fmi2Warning) return status;
    fmi2Status drained = drain_constructor_log(w); /* Reset re-runs the model's constructor */
    return drained > status ? drained : status;
}

/* The common shape: look up, apply the dead-instance policy, bracket the inner call. */
#define GUARDED(name, policy, params, args)                                 \
    fmi2Status fmi2##name params                                            \
    {                                                                       \
        Wrapper *w = registry_find(c, 0);                                   \
        if (!w || !may_proceed(w, "fmi2" #name, policy)) return fmi2Error;  \
        begin_call(w);                                                      \
        return end_call(w, inner.name args);                                \
    }

GUARDED(SetupExperiment, REFUSE_IF_DEAD,
        (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
         fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (w->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))
GUARDED(EnterInitializationMode, REFUSE_IF_DEAD, (fmi2Component c), (w->inner))

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Wrapper *w = registry_find(c, 0);
    if (!w || !may_proceed(w, "fmi2ExitInitializationMode", REFUSE_IF_DEAD)) return fmi2Error;
    forget_shared(w);
    begin_call(w);
    sharing = w; /* the model may attach its store now (dynplat_guard_share) */
    fmi2Status status = end_call(w, inner.ExitInitializationMode(w->inner));
    sharing = NULL;
    if (status >= fmi2Error) forget_shared(w);
    return status;
}
GUARDED(Terminate, REFUSE_IF_DEAD, (fmi2Component c), (w->inner))

fmi2Status fmi2GetReal(fmi2Component c, VR, fmi2Real value[])
{
    Wrapper *w = registry_find(c, 0);
    if (!w || !may_proceed(w, "fmi2GetReal", REFUSE_IF_DEAD)) return fmi2Error;
    if (get_shared(w, vr, nvr, value)) return fmi2OK;
    begin_call(w);
    return end_call(w, inner.GetReal(w->inner, vr, nvr, value));
}
GUARDED(GetInteger, REFUSE_IF_DEAD, (fmi2Component c, VR, fmi2Integer value[]), (w->inner, vr, nvr, value))
GUARDED(GetBoolean, REFUSE_IF_DEAD, (fmi2Component c, VR, fmi2Boolean value[]), (w->inner, vr, nvr, value))
GUARDED(GetString, REFUSE_IF_DEAD, (fmi2Component c, VR, fmi2String value[]), (w->inner, vr, nvr, value))
fmi2Status fmi2SetReal(fmi2Component c, VR, const fmi2Real value[])
{
    Wrapper *w = registry_find(c, 0);
    if (!w || !may_proceed(w, "fmi2SetReal", REFUSE_IF_DEAD)) return fmi2Error;
    if (set_shared(w, vr, nvr, value)) return fmi2OK;
    begin_call(w);
    return end_call(w, inner.SetReal(w->inner, vr, nvr, value));
}
GUARDED(SetInteger, REFUSE_IF_DEAD, (fmi2Component c, VR, const fmi2Integer value[]), (w->inner, vr, nvr, value))
GUARDED(SetBoolean, REFUSE_IF_DEAD, (fmi2Component c, VR, const fmi2Boolean value[]), (w->inner, vr, nvr, value))
GUARDED(SetString, REFUSE_IF_DEAD, (fmi2Component c, VR, const fmi2String value[]), (w->inner, vr, nvr, value))

/* FMU states are Python objects independent of the instance that made them, so a
 * replacement instance can restore them; pythonfmu's fmi2FreeFMUstate only drops
 * the reference to the state and never touches the (possibly dead) instance. */
GUARDED(GetFMUstate, REFUSE_IF_DEAD, (fmi2Component c, fmi2FMUstate *state), (w->inner, state))
GUARDED(SetFMUstate, REVIVE_IF_DEAD, (fmi2Component c, fmi2FMUstate state), (w->inner, state))
GUARDED(FreeFMUstate, FORWARD_IF_DEAD, (fmi2Component c, fmi2FMUstate *state), (w->inner, state))
GUARDED(SerializedFMUstateSize, REFUSE_IF_DEAD, (fmi2Component c, fmi2FMUstate state, size_t *size),
        (w->inner, state, size))
GUARDED(SerializeFMUstate, REFUSE_IF_DEAD, (fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size),
        (w->inner, state, bytes, size))
GUARDED(DeSerializeFMUstate, REVIVE_IF_DEAD,
        (fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state), (w->inner, bytes, size, state))

GUARDED(GetDirectionalDerivative, REFUSE_IF_DEAD,
        (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
         const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
        (w->inner, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown))
GUARDED(SetRealInputDerivatives, REFUSE_IF_DEAD,
        (fmi2Component c, VR, const fmi2Integer order[], const fmi2Real value[]), (w->inner, vr, nvr, order, value))
GUARDED(GetRealOutputDerivatives, REFUSE_IF_DEAD,
        (fmi2Component c, VR, const fmi2Integer order[], fmi2Real value[]), (w->inner, vr, nvr, order, value))
GUARDED(DoStep, REFUSE_IF_DEAD,
        (fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
         fmi2Boolean noSetFMUStatePriorToCurrentPoint),
        (w->inner, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint))
GUARDED(CancelStep, REFUSE_IF_DEAD, (fmi2Component c), (w->inner))

GUARDED(GetStatus, REFUSE_IF_DEAD, (fmi2Component c, const fmi2StatusKind s, fmi2Status *value), (w->inner, s, value))
GUARDED(GetRealStatus, REFUSE_IF_DEAD, (fmi2Component c, const fmi2StatusKind s, fmi2Real *value),
        (w->inner, s, value))
GUARDED(GetIntegerStatus, REFUSE_IF_DEAD, (fmi2Component c, const fmi2StatusKind s, fmi2Integer *value),
        (w->inner, s, value))
GUARDED(GetBooleanStatus, REFUSE_IF_DEAD, (fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value),
        (w->inner, s, value))
GUARDED(GetStringStatus, REFUSE_IF_DEAD, (fmi2Component c, const fmi2StatusKind s, fmi2String *value),
        (w->inner, s, value))

/* ---- one communication step in one call ----
 *
 * A master pays for every call into the FMU from Python (ctypes: about 0.5 us each), so
 * the guard offers the three calls of a step as one: fmi2SetReal(in), fmi2DoStep(t, h),
 * fmi2GetReal(out), each exactly as above, stopping at the first that returns worse than
 * fmi2Warning. *failed is then 0, 1 or 2 (which call), else -1; the result is the worst
 * status. A set or get with no references is skipped.
 */
FMI2_EXPORT fmi2Status dynplat_guard_step(fmi2Component c, const fmi2ValueReference in_vr[], size_t n_in,
                                          const fmi2Real in[], fmi2Real t, fmi2Real h,
                                          fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                          const fmi2ValueReference out_vr[], size_t n_out, fmi2Real out[],
                                          int *failed);

fmi2Status dynplat_guard_step(fmi2Component c, const fmi2ValueReference in_vr[], size_t n_in, const fmi2Real in[],
                              fmi2Real t, fmi2Real h, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                              const fmi2ValueReference out_vr[], size_t n_out, fmi2Real out[], int *failed)
{
    fmi2Status worst = fmi2OK, status;
    int ignored;
    if (!failed) failed = &ignored;
    *failed = 0;
    if (n_in) {
        status = fmi2SetReal(c, in_vr, n_in, in);
        if (status > fmi2Warning) return status;
        worst = status;
    }
    *failed = 1;
    status = fmi2DoStep(c, t, h, noSetFMUStatePriorToCurrentPoint);
    if (status > fmi2Warning) return status;
    if (status > worst) worst = status;
    *failed = 2;
    if (n_out) {
        status = fmi2GetReal(c, out_vr, n_out, out);
        if (status > fmi2Warning) return status;
        if (status > worst) worst = status;
    }
    *failed = -1;
    return worst;
}
