/*
 * fmu_state.c - fmi2GetFMUstate and the five functions around it.
 */
#include "guard.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- FMU states ----
 *
 * pythonfmu's FMU state is a Python object pointer that it dereferences unchecked, so the
 * guard hands out its own handles, registered like instances: a pointer the host made up,
 * freed twice or took from another FMU is refused without being touched. A handle also
 * records the FMI state the instance was in, which fmi2SetFMUstate restores, and the
 * serialized form starts with a header of the guard's (tag, the FMU's GUID, format version,
 * that state, the length and CRC-32 of what follows)
 * in front of the model's own bytes, which the model checks in turn.
 */
#define STATE_MAGIC 0x47535432u /* arbitrary tag ("GST2") */
#define SERIAL_TAG "dynplat-fmu state"
#define SERIAL_VERSION 1u

/* Written field by field after SERIAL_TAG (its NUL included), in the host's byte order. */
typedef struct {
    char guid[40];   /* GUARD_MODEL_GUID: a state is only for the FMU (and build) that wrote it */
    uint32_t version;
    uint32_t fmi_state;
    uint64_t length; /* of the model's bytes that follow */
    uint32_t crc;    /* CRC-32 (IEEE 802.3) of those bytes */
} SerialHeader;
#define SERIAL_HEADER (sizeof SERIAL_TAG + 40 + 3 * sizeof(uint32_t) + sizeof(uint64_t))

static void write_header(fmi2Byte *bytes, const SerialHeader *h)
{
    char *p = bytes;
    memcpy(p, SERIAL_TAG, sizeof SERIAL_TAG), p += sizeof SERIAL_TAG;
    memcpy(p, h->guid, 40), p += 40;
    memcpy(p, &h->version, 4), p += 4;
    memcpy(p, &h->fmi_state, 4), p += 4;
    memcpy(p, &h->length, 8), p += 8;
    memcpy(p, &h->crc, 4);
}

static void read_header(const fmi2Byte *bytes, SerialHeader *h)
{
    const char *p = bytes + sizeof SERIAL_TAG;
    memcpy(h->guid, p, 40), p += 40;
    h->guid[39] = '\0';
    memcpy(&h->version, p, 4), p += 4;
    memcpy(&h->fmi_state, p, 4), p += 4;
    memcpy(&h->length, p, 8), p += 8;
    memcpy(&h->crc, p, 4);
}

/* A truncated, padded or altered state is refused here, before the model parses it. */
static uint32_t crc32(const fmi2Byte *data, size_t n)
{
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= (unsigned char)data[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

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

/* The handle a host passes in, if the FMU handed it out; NULL = refused (logged). */
static GuardState *known_state(Wrapper *w, const char *function, fmi2FMUstate state)
{
    GuardState *s = state_find(state, 0);
    if (!s) guard_error(w, function, "FMUstate is not a state of this FMU");
    return s;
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
    GuardState *s = known_state(w, "fmi2SetFMUstate", state);
    if (!s) return fmi2Error;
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
    GuardState *s = known_state(w, "fmi2SerializedFMUstateSize", state);
    if (!s) return fmi2Error;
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
    GuardState *s = known_state(w, "fmi2SerializeFMUstate", state);
    if (!s) return fmi2Error;
    size_t model = 0;
    fmi2Status status = inner_serialized_size(w, s, &model);
    if (!succeeded(status)) return status;
    if (size != SERIAL_HEADER + model) {
        guard_error(w, "fmi2SerializeFMUstate", "size is %zu bytes; fmi2SerializedFMUstateSize gave %zu", size,
                    SERIAL_HEADER + model);
        return fmi2Error;
    }
    begin_call(w);
    status = end_call(w, inner.SerializeFMUstate(w->inner, s->inner, bytes + SERIAL_HEADER, model));
    if (!succeeded(status)) return status;
    SerialHeader header = {{0}, SERIAL_VERSION, s->fmi_state, model, crc32(bytes + SERIAL_HEADER, model)};
    snprintf(header.guid, sizeof header.guid, "%s", GUARD_MODEL_GUID);
    write_header(bytes, &header);
    return status;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state)
{
    Wrapper *w = enter(c, "fmi2DeSerializeFMUstate", ALLOWED_DeSerializeFMUstate, FORWARD_IF_DEAD);
    if (!w) return fmi2Error;
    REQUIRE(w, "fmi2DeSerializeFMUstate", state);
    if (size) REQUIRE(w, "fmi2DeSerializeFMUstate", bytes);
    SerialHeader header;
    if (size < SERIAL_HEADER || memcmp(bytes, SERIAL_TAG, sizeof SERIAL_TAG) != 0) {
        guard_error(w, "fmi2DeSerializeFMUstate", "the %zu bytes are not a serialized state of a dynplat-fmu FMU",
                    size);
        return fmi2Error;
    }
    read_header(bytes, &header);
    if (strcmp(header.guid, GUARD_MODEL_GUID) != 0) {
        guard_error(w, "fmi2DeSerializeFMUstate", "the state was written by the FMU with GUID '%s', not this one ('%s')",
                    header.guid, GUARD_MODEL_GUID);
        return fmi2Error;
    }
    if (header.version != SERIAL_VERSION || !valid_fmi_state(header.fmi_state)) {
        guard_error(w, "fmi2DeSerializeFMUstate", "serialized state format %u (this FMU reads %u) or FMI state %u "
                    "is unknown", (unsigned)header.version, SERIAL_VERSION, (unsigned)header.fmi_state);
        return fmi2Error;
    }
    if (header.length != size - SERIAL_HEADER || header.crc != crc32(bytes + SERIAL_HEADER, size - SERIAL_HEADER)) {
        guard_error(w, "fmi2DeSerializeFMUstate", "the serialized state is damaged: %zu bytes after the header where "
                    "it says %llu, or its checksum does not match", size - SERIAL_HEADER,
                    (unsigned long long)header.length);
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
    keep_state(w, s, made, header.fmi_state, state);
    return status;
}

