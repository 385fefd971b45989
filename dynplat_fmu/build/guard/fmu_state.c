/*
 * fmu_state.c - fmi2GetFMUstate and the five functions around it.
 */
#include "guard.h"

#include <stdlib.h>
#include <string.h>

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

