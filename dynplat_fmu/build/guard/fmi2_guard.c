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
#include <strings.h>
#include <unistd.h>

#ifndef GUARD_INNER_LIBRARY
#error "define GUARD_INNER_LIBRARY as the file name of pythonfmu's library, e.g. -DGUARD_INNER_LIBRARY='\"Model_pythonfmu.so\"'"
#endif
#ifndef GUARD_MODEL_GUID
#error "define GUARD_MODEL_GUID as the guid of the FMU's modelDescription.xml"
#endif

/* The standard FMI 2.0 headers, as fmpy ships them (guard.py passes their folder with -I). */
#include "fmi2Functions.h"

#define VR const fmi2ValueReference vr[], size_t nvr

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

/* ---- the FMI 2.0 co-simulation states (the table of allowed calls is further down) ---- */
enum {
    S_INSTANTIATED = 1u << 0,
    S_INIT_MODE = 1u << 1,
    S_STEP_COMPLETE = 1u << 2,
    S_STEP_IN_PROGRESS = 1u << 3,
    S_STEP_FAILED = 1u << 4,
    S_STEP_CANCELED = 1u << 5,
    S_TERMINATED = 1u << 6,
};
#define S_ANY (S_INSTANTIATED | S_INIT_MODE | S_STEP_COMPLETE | S_STEP_IN_PROGRESS | S_STEP_FAILED | \
               S_STEP_CANCELED | S_TERMINATED)
#define S_READABLE (S_INIT_MODE | S_STEP_COMPLETE | S_STEP_FAILED | S_STEP_CANCELED | S_TERMINATED)
#define S_SETTABLE (S_INSTANTIATED | S_INIT_MODE | S_STEP_COMPLETE)
#define S_STATUS (S_STEP_COMPLETE | S_STEP_IN_PROGRESS | S_STEP_FAILED | S_TERMINATED)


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
    unsigned state;  /* one of the FMI 2.0 states below */
    char *link_dir;  /* a private folder whose link names the FMU when its path would confuse pythonfmu */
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

static void remove_link_dir(char *dir);

static void destroy_wrapper(Wrapper *w)
{
    w->magic = 0;
    free_categories(w);
    free(w->instance_name);
    free(w->guid);
    free(w->resource_location);
    remove_link_dir(w->link_dir);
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

FMI2_Export int dynplat_guard_share(double *inputs, const double *lo, const double *hi, size_t n_in,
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
    if (status == fmi2OK || status == fmi2Warning) {
        w->state = S_INSTANTIATED; /* a new Python object */
        return 1;
    }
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

/* ---- the FMI 2.0 co-simulation state machine ----
 *
 * FMI 2.0.4 section 4.2.4 ("State Machine of Calling Sequence from Master to Slave") as one
 * table: the states in which each function may be called, the way Reference-FMUs'
 * src/fmi2Functions.c keeps it. A call in any other state returns fmi2Error, logs why and
 * changes nothing. A model's fmi2Error (a refused value or step) leaves the state as it was:
 * the product's FMUs keep the previous value and stay usable, which the standard allows
 * (it restricts what a master may call afterwards, not what an FMU must refuse). The
 * slaves are synchronous, so stepInProgress and stepCanceled never occur; stepFailed is
 * reached by an fmi2DoStep that returns fmi2Discard.
 */
#define ALLOWED_STATES(X)                                                                                \
    X(SetDebugLogging, S_ANY) X(Reset, S_ANY)                                                            \
    X(SetupExperiment, S_INSTANTIATED) X(EnterInitializationMode, S_INSTANTIATED)                        \
    X(ExitInitializationMode, S_INIT_MODE) X(Terminate, S_STEP_COMPLETE | S_STEP_FAILED)                 \
    X(GetReal, S_READABLE) X(GetInteger, S_READABLE) X(GetBoolean, S_READABLE) X(GetString, S_READABLE) \
    X(SetReal, S_SETTABLE) X(SetInteger, S_SETTABLE) X(SetBoolean, S_SETTABLE) X(SetString, S_SETTABLE) \
    X(GetFMUstate, S_ANY) X(SetFMUstate, S_ANY) X(FreeFMUstate, S_ANY)                                   \
    X(SerializedFMUstateSize, S_ANY) X(SerializeFMUstate, S_ANY) X(DeSerializeFMUstate, S_ANY)           \
    X(GetDirectionalDerivative, S_READABLE)                                                              \
    X(SetRealInputDerivatives, S_SETTABLE)                                                               \
    X(GetRealOutputDerivatives, S_STEP_COMPLETE | S_STEP_FAILED | S_STEP_CANCELED | S_TERMINATED)        \
    X(DoStep, S_STEP_COMPLETE) X(CancelStep, S_STEP_IN_PROGRESS)                                         \
    X(GetStatus, S_STATUS) X(GetRealStatus, S_STATUS) X(GetIntegerStatus, S_STATUS)                      \
    X(GetBooleanStatus, S_STATUS) X(GetStringStatus, S_STATUS)

#define DECLARE_MASK(name, states) enum { ALLOWED_##name = (states) };
ALLOWED_STATES(DECLARE_MASK)

static const char *state_name(unsigned state)
{
    switch (state) {
    case S_INSTANTIATED: return "instantiated";
    case S_INIT_MODE: return "initializationMode";
    case S_STEP_COMPLETE: return "stepComplete";
    case S_STEP_IN_PROGRESS: return "stepInProgress";
    case S_STEP_FAILED: return "stepFailed";
    case S_STEP_CANCELED: return "stepCanceled";
    case S_TERMINATED: return "terminated";
    default: return "unknown";
    }
}

/* Looks the instance up and checks the table and the dead-instance policy; NULL = refused. */
static Wrapper *enter(fmi2Component c, const char *function, unsigned allowed, int policy)
{
    Wrapper *w = registry_find(c, 0);
    if (!w) return NULL;
    if (!(w->state & allowed)) {
        guard_error(w, function, "not allowed in state %s (FMI 2.0 section 4.2.4)", state_name(w->state));
        return NULL;
    }
    return may_proceed(w, function, policy) ? w : NULL;
}

/* FMI 2.0: an array argument may only be NULL when its length is 0. */
#define REQUIRE(w, function, pointer)                                                  \
    if (!(pointer)) {                                                                  \
        guard_error(w, function, "%s must not be NULL", #pointer);                     \
        return fmi2Error;                                                              \
    }

static int succeeded(fmi2Status status) { return status == fmi2OK || status == fmi2Warning; }

/* ---- resource location ----
 *
 * pythonfmu 0.7 only replaces "%20" by a space and strips "file://", so any other
 * percent-encoded byte, "file:/path" or "file://localhost/path" gave it a folder that does
 * not exist, and it then called a NULL Python object (SIGSEGV in the host). The guard
 * decodes the URI as RFC 8089 defines a local file URI, checks that the folder holds the
 * entry module, and hands pythonfmu a plain absolute path. A path pythonfmu would still
 * rewrite (one containing "%20") is reached through a link in a private folder instead.
 * Hosts that pass NULL or "" (Reference-FMUs issue 342) get the FMU's own resources folder,
 * found from the guard's location (binaries/linux64/ beside resources/).
 */
static int hex_value(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* Writes the local path of a file URI into path; returns NULL or why it is not one. */
static const char *uri_to_path(const char *uri, char *path, size_t size)
{
    if (strncasecmp(uri, "file:", 5) != 0) return "is not a file URI (RFC 8089)";
    const char *p = uri + 5;
    if (p[0] == '/' && p[1] == '/') { /* an authority: empty or localhost */
        p += 2;
        const char *end = strchr(p, '/');
        if (!end) return "names no path";
        size_t host = (size_t)(end - p);
        if (host && !(host == 9 && strncasecmp(p, "localhost", 9) == 0))
            return "names another host; only local files can be loaded";
        p = end;
    }
    if (*p != '/') return "has no absolute path";
    size_t n = 0;
    for (; *p && *p != '?' && *p != '#'; p++) {
        char c = *p;
        if (c == '%') {
            int hi = hex_value(p[1]), lo = hi < 0 ? -1 : hex_value(p[2]);
            if (hi < 0 || lo < 0) return "has a '%' that is not followed by two hexadecimal digits";
            c = (char)(hi * 16 + lo);
            if (!c) return "encodes a NUL byte";
            p += 2;
        }
        if (c == '/' && n && path[n - 1] == '/') continue; /* "//" would still read as "file://" */
        if (n + 1 >= size) return "is too long";
        path[n++] = c;
    }
    while (n > 1 && path[n - 1] == '/') n--;
    path[n] = '\0';
    return NULL;
}

static void remove_link_dir(char *dir)
{
    if (!dir) return;
    char link[PATH_MAX];
    if (snprintf(link, sizeof link, "%s/fmu", dir) < (int)sizeof link) unlink(link);
    rmdir(dir);
    free(dir);
}

/* The resource folder as pythonfmu must see it, into w->resource_location; 0 = refused (logged). */
static int locate_resources(Wrapper *w, const fmi2CallbackFunctions *host, fmi2String uri)
{
    char path[PATH_MAX], check[PATH_MAX + 32];
    if (!uri || !*uri) {
        if (snprintf(path, sizeof path, "%s/../../resources", guard_directory) >= (int)sizeof path) return 0;
        char resolved[PATH_MAX];
        if (realpath(path, resolved)) snprintf(path, sizeof path, "%s", resolved);
    } else {
        const char *why = uri_to_path(uri, path, sizeof path);
        if (why) {
            char text[PATH_MAX + 256];
            snprintf(text, sizeof text, "fmi2Instantiate: fmuResourceLocation '%.2048s' %s", uri, why);
            host_log(host, w->instance_name, fmi2Error, "logStatusError", text);
            return 0;
        }
    }
    snprintf(check, sizeof check, "%s/slavemodule.txt", path);
    if (access(check, R_OK) != 0) {
        char text[2 * PATH_MAX + 256];
        snprintf(text, sizeof text,
                 "fmi2Instantiate: the resource folder '%.2048s' (fmuResourceLocation '%.1024s') has no readable "
                 "slavemodule.txt: not this FMU's resources folder, or the FMU was not extracted completely",
                 path, uri ? uri : "(NULL)");
        host_log(host, w->instance_name, fmi2Error, "logStatusError", text);
        return 0;
    }
    if (strstr(path, "%20")) {
        char dir[] = "/tmp/dynplat_fmu_XXXXXX", link[PATH_MAX], target[PATH_MAX];
        char *slash = strrchr(path, '/');
        if (!mkdtemp(dir)) return 0;
        w->link_dir = strdup(dir);
        snprintf(target, sizeof target, "%.*s", (int)(slash - path), path); /* the FMU's folder */
        snprintf(link, sizeof link, "%s/fmu", dir);
        if (!w->link_dir || symlink(target, link) != 0) return 0;
        snprintf(path, sizeof path, "%s/resources", link);
    }
    return (w->resource_location = strdup(path)) != NULL;
}

/* ---- FMU states ----
 *
 * pythonfmu's FMU state is a Python object pointer that it dereferences unchecked, so the
 * guard hands out its own handles, registered like instances: a pointer the host made up,
 * freed twice or took from another FMU is refused without being touched. A handle also
 * records the FMI state the instance was in, which fmi2SetFMUstate restores, and the
 * serialized form starts with a header of the guard's (tag, format version, that state)
 * in front of the model's own bytes, which the model checks in turn.
 */
#define STATE_MAGIC 0x47535432u /* arbitrary tag ("GST2") */
#define SERIAL_TAG "dynplat-fmu state"
#define SERIAL_VERSION 1u
#define SERIAL_HEADER (sizeof SERIAL_TAG + 2 * sizeof(unsigned))

typedef struct GuardState {
    unsigned magic;
    struct GuardState *next;
    fmi2FMUstate inner;
    unsigned fmi_state;
} GuardState;

static GuardState *states;

static void state_add(GuardState *s)
{
    pthread_mutex_lock(&registry_lock);
    s->next = states;
    states = s;
    pthread_mutex_unlock(&registry_lock);
}

static GuardState *state_find(fmi2FMUstate handle, int unlink)
{
    GuardState *found = NULL;
    pthread_mutex_lock(&registry_lock);
    for (GuardState **link = &states; *link; link = &(*link)->next) {
        if ((void *)*link == handle) {
            found = *link;
            if (unlink) *link = found->next;
            break;
        }
    }
    pthread_mutex_unlock(&registry_lock);
    return found && found->magic == STATE_MAGIC ? found : NULL;
}

/* An existing handle the host passes in to be overwritten, or a new one; NULL = refused (logged). */
static GuardState *target_state(Wrapper *w, const char *function, fmi2FMUstate *handle)
{
    if (*handle) {
        GuardState *s = state_find(*handle, 0);
        if (!s) guard_error(w, function, "*FMUstate is not a state of this FMU (nor NULL)");
        return s;
    }
    GuardState *s = calloc(1, sizeof *s);
    if (s) s->magic = STATE_MAGIC;
    return s;
}

/* Stores a state the model made in s (replacing what it held) and hands it out. */
static void keep_state(Wrapper *w, GuardState *s, fmi2FMUstate inner_state, unsigned fmi_state, fmi2FMUstate *handle)
{
    if (s->inner) inner.FreeFMUstate(w->inner, &s->inner);
    s->inner = inner_state;
    s->fmi_state = fmi_state;
    if (*handle != s) state_add(s);
    *handle = s;
}

static void discard_new_state(GuardState *s, fmi2FMUstate *handle)
{
    if (*handle != s) free(s);
}

static int valid_fmi_state(unsigned state) { return state && !(state & (state - 1)) && (state & S_ANY); }

/* ---- FMI 2.0 functions ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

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
    if (!instanceName || !*instanceName) {
        host_log(functions, instanceName, fmi2Error, "logStatusError",
                 "fmi2Instantiate: instanceName must be a non-empty string");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        host_log(functions, instanceName, fmi2Error, "logStatusError",
                 "fmi2Instantiate: this FMU implements co-simulation only (fmuType must be fmi2CoSimulation)");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, GUARD_MODEL_GUID) != 0) {
        char text[512];
        snprintf(text, sizeof text, "fmi2Instantiate: GUID '%.128s' does not match this FMU's '%s' "
                 "(modelDescription.xml and binary from different builds?)", fmuGUID ? fmuGUID : "(NULL)",
                 GUARD_MODEL_GUID);
        host_log(functions, instanceName, fmi2Error, "logStatusError", text);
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
    if (!w->instance_name || !w->guid || !locate_resources(w, functions, fmuResourceLocation) ||
        !instantiate_inner(w)) {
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
    Wrapper *w = enter(c, "fmi2SetDebugLogging", ALLOWED_SetDebugLogging, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    if (nCategories) REQUIRE(w, "fmi2SetDebugLogging", categories);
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
    Wrapper *w = enter(c, "fmi2Reset", ALLOWED_Reset, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    if (w->dead) return may_proceed(w, "fmi2Reset", REVIVE_IF_DEAD) ? fmi2OK : fmi2Error;
    forget_shared(w); /* Reset replaces the Python object that owns the store */
    begin_call(w);
    fmi2Status status = end_call(w, inner.Reset(w->inner));
    if (!succeeded(status)) return status;
    w->state = S_INSTANTIATED;
    fmi2Status drained = drain_constructor_log(w); /* Reset re-runs the model's constructor */
    return drained > status ? drained : status;
}

/* The common shape: look up, check the state table and the dead-instance policy, bracket the inner call. */
#define GUARDED(name, policy, params, args)                                           \
    fmi2Status fmi2##name params                                                      \
    {                                                                                 \
        Wrapper *w = enter(c, "fmi2" #name, ALLOWED_##name, policy);                  \
        if (!w) return fmi2Error;                                                     \
        begin_call(w);                                                                \
        return end_call(w, inner.name args);                                          \
    }

/* The same for get and set: both arrays are required when nvr > 0. */
#define GUARDED_VALUES(name, type)                                                    \
    fmi2Status fmi2##name(fmi2Component c, VR, type value[])                          \
    {                                                                                 \
        Wrapper *w = enter(c, "fmi2" #name, ALLOWED_##name, REFUSE_IF_DEAD);          \
        if (!w) return fmi2Error;                                                     \
        if (nvr) {                                                                    \
            REQUIRE(w, "fmi2" #name, vr);                                             \
            REQUIRE(w, "fmi2" #name, value);                                          \
        }                                                                             \
        begin_call(w);                                                                \
        return end_call(w, inner.name(w->inner, vr, nvr, value));                     \
    }

GUARDED(SetupExperiment, REFUSE_IF_DEAD,
        (fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance, fmi2Real startTime,
         fmi2Boolean stopTimeDefined, fmi2Real stopTime),
        (w->inner, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime))

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    Wrapper *w = enter(c, "fmi2EnterInitializationMode", ALLOWED_EnterInitializationMode, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    begin_call(w);
    fmi2Status status = end_call(w, inner.EnterInitializationMode(w->inner));
    if (succeeded(status)) w->state = S_INIT_MODE;
    return status;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Wrapper *w = enter(c, "fmi2ExitInitializationMode", ALLOWED_ExitInitializationMode, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    forget_shared(w);
    begin_call(w);
    sharing = w; /* the model may attach its store now (dynplat_guard_share) */
    fmi2Status status = end_call(w, inner.ExitInitializationMode(w->inner));
    sharing = NULL;
    if (succeeded(status))
        w->state = S_STEP_COMPLETE;
    else
        forget_shared(w);
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    Wrapper *w = enter(c, "fmi2Terminate", ALLOWED_Terminate, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    begin_call(w);
    fmi2Status status = end_call(w, inner.Terminate(w->inner));
    if (succeeded(status)) w->state = S_TERMINATED;
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, VR, fmi2Real value[])
{
    Wrapper *w = enter(c, "fmi2GetReal", ALLOWED_GetReal, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    if (nvr) {
        REQUIRE(w, "fmi2GetReal", vr);
        REQUIRE(w, "fmi2GetReal", value);
    }
    if (get_shared(w, vr, nvr, value)) return fmi2OK;
    begin_call(w);
    return end_call(w, inner.GetReal(w->inner, vr, nvr, value));
}
GUARDED_VALUES(GetInteger, fmi2Integer)
GUARDED_VALUES(GetBoolean, fmi2Boolean)
GUARDED_VALUES(GetString, fmi2String)

fmi2Status fmi2SetReal(fmi2Component c, VR, const fmi2Real value[])
{
    Wrapper *w = enter(c, "fmi2SetReal", ALLOWED_SetReal, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    if (nvr) {
        REQUIRE(w, "fmi2SetReal", vr);
        REQUIRE(w, "fmi2SetReal", value);
    }
    if (set_shared(w, vr, nvr, value)) return fmi2OK;
    begin_call(w);
    return end_call(w, inner.SetReal(w->inner, vr, nvr, value));
}
GUARDED_VALUES(SetInteger, const fmi2Integer)
GUARDED_VALUES(SetBoolean, const fmi2Boolean)
GUARDED_VALUES(SetString, const fmi2String)

/* pythonfmu's states are Python objects independent of the instance that made them, so a
 * replacement instance can restore them; its fmi2FreeFMUstate only drops the reference to
 * the state and never touches the (possibly dead) instance. */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Wrapper *w = enter(c, "fmi2GetFMUstate", ALLOWED_GetFMUstate, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    REQUIRE(w, "fmi2GetFMUstate", state);
    GuardState *s = target_state(w, "fmi2GetFMUstate", state);
    if (!s) return fmi2Error;
    fmi2FMUstate made = NULL;
    begin_call(w);
    fmi2Status status = end_call(w, inner.GetFMUstate(w->inner, &made));
    if (!succeeded(status) || !made) {
        discard_new_state(s, state);
        return status > fmi2Error ? status : fmi2Error;
    }
    keep_state(w, s, made, w->state, state);
    return status;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    Wrapper *w = enter(c, "fmi2SetFMUstate", ALLOWED_SetFMUstate, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    GuardState *s = state_find(state, 0);
    if (!s) {
        guard_error(w, "fmi2SetFMUstate", "FMUstate is not a state of this FMU");
        return fmi2Error;
    }
    if (!may_proceed(w, "fmi2SetFMUstate", REVIVE_IF_DEAD)) return fmi2Error;
    begin_call(w);
    fmi2Status status = end_call(w, inner.SetFMUstate(w->inner, s->inner));
    if (succeeded(status)) w->state = s->fmi_state;
    return status;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    Wrapper *w = enter(c, "fmi2FreeFMUstate", ALLOWED_FreeFMUstate, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    if (!state || !*state) return fmi2OK; /* FMI 2.0: nothing to free */
    GuardState *s = state_find(*state, 1);
    if (!s) {
        guard_error(w, "fmi2FreeFMUstate", "*FMUstate is not a state of this FMU");
        return fmi2Error;
    }
    begin_call(w);
    fmi2Status status = end_call(w, inner.FreeFMUstate(w->inner, &s->inner));
    s->magic = 0;
    free(s);
    *state = NULL;
    return status;
}

/* The model's serialized size of a state; 0 = failed (logged). */
static fmi2Status inner_serialized_size(Wrapper *w, GuardState *s, size_t *size)
{
    begin_call(w);
    return end_call(w, inner.SerializedFMUstateSize(w->inner, s->inner, size));
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    Wrapper *w = enter(c, "fmi2SerializedFMUstateSize", ALLOWED_SerializedFMUstateSize, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    REQUIRE(w, "fmi2SerializedFMUstateSize", size);
    GuardState *s = state_find(state, 0);
    if (!s) {
        guard_error(w, "fmi2SerializedFMUstateSize", "FMUstate is not a state of this FMU");
        return fmi2Error;
    }
    size_t model = 0;
    fmi2Status status = inner_serialized_size(w, s, &model);
    if (succeeded(status)) *size = SERIAL_HEADER + model;
    return status;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    Wrapper *w = enter(c, "fmi2SerializeFMUstate", ALLOWED_SerializeFMUstate, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    REQUIRE(w, "fmi2SerializeFMUstate", bytes);
    GuardState *s = state_find(state, 0);
    if (!s) {
        guard_error(w, "fmi2SerializeFMUstate", "FMUstate is not a state of this FMU");
        return fmi2Error;
    }
    size_t model = 0;
    fmi2Status status = inner_serialized_size(w, s, &model);
    if (!succeeded(status)) return status;
    if (size != SERIAL_HEADER + model) {
        guard_error(w, "fmi2SerializeFMUstate", "size is %zu bytes; fmi2SerializedFMUstateSize gave %zu", size,
                    SERIAL_HEADER + model);
        return fmi2Error;
    }
    unsigned header[2] = {SERIAL_VERSION, s->fmi_state};
    memcpy(bytes, SERIAL_TAG, sizeof SERIAL_TAG);
    memcpy(bytes + sizeof SERIAL_TAG, header, sizeof header);
    begin_call(w);
    return end_call(w, inner.SerializeFMUstate(w->inner, s->inner, bytes + SERIAL_HEADER, model));
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Wrapper *w = enter(c, "fmi2DeSerializeFMUstate", ALLOWED_DeSerializeFMUstate, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    REQUIRE(w, "fmi2DeSerializeFMUstate", state);
    if (size) REQUIRE(w, "fmi2DeSerializeFMUstate", bytes);
    unsigned header[2];
    if (size < SERIAL_HEADER || memcmp(bytes, SERIAL_TAG, sizeof SERIAL_TAG) != 0) {
        guard_error(w, "fmi2DeSerializeFMUstate", "the %zu bytes are not a serialized state of a dynplat-fmu FMU",
                    size);
        return fmi2Error;
    }
    memcpy(header, bytes + sizeof SERIAL_TAG, sizeof header);
    if (header[0] != SERIAL_VERSION || !valid_fmi_state(header[1])) {
        guard_error(w, "fmi2DeSerializeFMUstate", "serialized state format %u (this FMU reads %u) or FMI state %u "
                    "is unknown", header[0], SERIAL_VERSION, header[1]);
        return fmi2Error;
    }
    GuardState *s = target_state(w, "fmi2DeSerializeFMUstate", state);
    if (!s) return fmi2Error;
    if (!may_proceed(w, "fmi2DeSerializeFMUstate", REVIVE_IF_DEAD)) {
        discard_new_state(s, state);
        return fmi2Error;
    }
    fmi2FMUstate made = NULL;
    begin_call(w);
    fmi2Status status =
        end_call(w, inner.DeSerializeFMUstate(w->inner, bytes + SERIAL_HEADER, size - SERIAL_HEADER, &made));
    if (!succeeded(status) || !made) {
        discard_new_state(s, state);
        return status > fmi2Error ? status : fmi2Error;
    }
    keep_state(w, s, made, header[1], state);
    return status;
}

GUARDED(GetDirectionalDerivative, REFUSE_IF_DEAD,
        (fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
         const fmi2ValueReference vKnown_ref[], size_t nKnown, const fmi2Real dvKnown[], fmi2Real dvUnknown[]),
        (w->inner, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown))
GUARDED(SetRealInputDerivatives, REFUSE_IF_DEAD,
        (fmi2Component c, VR, const fmi2Integer order[], const fmi2Real value[]), (w->inner, vr, nvr, order, value))
GUARDED(GetRealOutputDerivatives, REFUSE_IF_DEAD,
        (fmi2Component c, VR, const fmi2Integer order[], fmi2Real value[]), (w->inner, vr, nvr, order, value))

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    Wrapper *w = enter(c, "fmi2DoStep", ALLOWED_DoStep, REFUSE_IF_DEAD);
    if (!w) return fmi2Error;
    if (!__builtin_isfinite(currentCommunicationPoint)) {
        guard_error(w, "fmi2DoStep", "currentCommunicationPoint = %g is not finite", currentCommunicationPoint);
        return fmi2Error;
    }
    begin_call(w);
    fmi2Status status = end_call(w, inner.DoStep(w->inner, currentCommunicationPoint, communicationStepSize,
                                                 noSetFMUStatePriorToCurrentPoint));
    if (status == fmi2Discard) w->state = S_STEP_FAILED;
    return status;
}
GUARDED(CancelStep, REFUSE_IF_DEAD, (fmi2Component c), (w->inner))

/* The status inquiries with their result pointer required. */
#define GUARDED_STATUS(name, type)                                                    \
    fmi2Status fmi2##name(fmi2Component c, const fmi2StatusKind s, type *value)       \
    {                                                                                 \
        Wrapper *w = enter(c, "fmi2" #name, ALLOWED_##name, REFUSE_IF_DEAD);          \
        if (!w) return fmi2Error;                                                     \
        REQUIRE(w, "fmi2" #name, value);                                              \
        begin_call(w);                                                                \
        return end_call(w, inner.name(w->inner, s, value));                           \
    }
GUARDED_STATUS(GetStatus, fmi2Status)
GUARDED_STATUS(GetRealStatus, fmi2Real)
GUARDED_STATUS(GetIntegerStatus, fmi2Integer)
GUARDED_STATUS(GetBooleanStatus, fmi2Boolean)
GUARDED_STATUS(GetStringStatus, fmi2String)

/* ---- one communication step in one call ----
 *
 * A master pays for every call into the FMU from Python (ctypes: about 0.5 us each), so
 * the guard offers the three calls of a step as one: fmi2SetReal(in), fmi2DoStep(t, h),
 * fmi2GetReal(out), each exactly as above, stopping at the first that returns worse than
 * fmi2Warning. *failed is then 0, 1 or 2 (which call), else -1; the result is the worst
 * status. A set or get with no references is skipped.
 */
FMI2_Export fmi2Status dynplat_guard_step(fmi2Component c, const fmi2ValueReference in_vr[], size_t n_in,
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
