/*
 * interpreter.c - loading pythonfmu's library, and the embedded interpreter's life.
 */
#include "guard.h"

#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef GUARD_INNER_LIBRARY
#error "define GUARD_INNER_LIBRARY as the file name of pythonfmu's library, e.g. -DGUARD_INNER_LIBRARY='\"Model_pythonfmu.so\"'"
#endif

char guard_directory[PATH_MAX];
struct inner_functions inner;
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

static void load_once(void)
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


const char *load_inner(void)
{
    pthread_once(&inner_once, load_once);
    return inner_loaded ? NULL : inner_error;
}
