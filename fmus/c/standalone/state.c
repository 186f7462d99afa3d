/* fmus standalone: FMU states and their serialization (see state.h). */
#include "state.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../common/pytext.h"

/* ---------------------------------------------------------------- states */

static void copy_snapshot(const FmuTable *table, Snapshot *to, const Snapshot *from)
{
    double *reals = to->reals;
    int *ints = to->ints;
    unsigned char *model = to->model;
    *to = *from;                    /* the clock, the flags, the error */
    to->reals = reals;
    to->ints = ints;
    to->model = model;
    memcpy(reals, from->reals, table->n_variables * sizeof *reals);
    memcpy(ints, from->ints, table->n_variables * sizeof *ints);
    memcpy(model, from->model, table->size());
}

State *fmus_state_of(const void *handle)
{
    return fmus_handle_object(&fmus_handles, handle, FMUS_LIVE_STATE);
}

State *fmus_state_take(Instance *owner)
{
    const FmuTable *table = owner->table;
    size_t n = table->n_variables ? table->n_variables : 1, size = table->size() ? table->size() : 1;
    State *state = calloc(1, sizeof *state);
    if (!state)
        return NULL;
    state->snapshot.reals = malloc(n * sizeof(double));
    state->snapshot.ints = malloc(n * sizeof(int));
    state->snapshot.model = malloc(size);
    state->handle = fmus_handle_new(&fmus_handles, FMUS_LIVE_STATE, state);
    if (!state->snapshot.reals || !state->snapshot.ints || !state->snapshot.model || !state->handle) {
        fmus_handle_free(&fmus_handles, state->handle);
        free(state->snapshot.reals);
        free(state->snapshot.ints);
        free(state->snapshot.model);
        free(state);
        return NULL;
    }
    copy_snapshot(table, &state->snapshot, &owner->now);
    state->owner = owner;
    state->next = owner->states;
    owner->states = state;
    return state;
}

void fmus_state_retake(Instance *instance, State *state)
{
    copy_snapshot(instance->table, &state->snapshot, &instance->now);
}

void fmus_state_restore(Instance *instance, const State *state)
{
    Snapshot *now = &instance->now;
    copy_snapshot(instance->table, now, &state->snapshot);
    if (!now->model_ready && (instance->phase == FMUS_INITIALIZATION || instance->phase == FMUS_STEP)) {
        now->needs_setup = now->dirty = 1;
        fmus_refresh(instance);
    }
}

void fmus_state_free(State *state)
{
    State **link = &state->owner->states;
    while (*link && *link != state)
        link = &(*link)->next;
    if (*link)
        *link = state->next;
    fmus_handle_free(&fmus_handles, state->handle);
    free(state->snapshot.reals);
    free(state->snapshot.ints);
    free(state->snapshot.model);
    free(state);
}

void fmus_states_free_all(Instance *instance)
{
    while (instance->states)
        fmus_state_free(instance->states);
}

/* ---------------------------------------------------------------- serialization */

#define MAGIC "FMUSTATE"
#define FORMAT 1u
#define HEADER 16                   /* the magic, the format, the token's length */

static unsigned char *put_u32(unsigned char *p, uint32_t v)
{
    int i;
    for (i = 0; i < 4; i++)
        *p++ = (unsigned char)(v >> (8 * i));
    return p;
}

static unsigned char *put_u64(unsigned char *p, uint64_t v)
{
    int i;
    for (i = 0; i < 8; i++)
        *p++ = (unsigned char)(v >> (8 * i));
    return p;
}

static unsigned char *put_double(unsigned char *p, double x)
{
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    return put_u64(p, bits);
}

static uint32_t get_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static uint64_t get_u64(const unsigned char *p)
{
    return (uint64_t)get_u32(p) | (uint64_t)get_u32(p + 4) << 32;
}

static double get_double(const unsigned char *p)
{
    uint64_t bits = get_u64(p);
    double x;
    memcpy(&x, &bits, sizeof x);
    return x;
}

/* The bytes of a state with an error message of `error` bytes. */
static size_t size_with(const FmuTable *table, size_t error)
{
    return HEADER + strlen(table->token) + 4 + 8 + 5 * 8 + 4 + 4 + error + table->n_variables * (8 + 4) +
           table->size();
}

size_t fmus_serialized_size(const Instance *instance, const State *state)
{
    return size_with(instance->table, strlen(state->snapshot.error));
}

void fmus_serialize(const Instance *instance, const State *state, unsigned char *bytes)
{
    const FmuTable *table = instance->table;
    const Snapshot *s = &state->snapshot;
    size_t token = strlen(table->token), error = strlen(s->error), i;
    unsigned char *p = bytes;
    memcpy(p, MAGIC, 8);
    p = put_u32(p + 8, FORMAT);
    p = put_u32(p, (uint32_t)token);
    memcpy(p, table->token, token);
    p = put_u32(p + token, (uint32_t)table->n_variables);
    p = put_u64(p, (uint64_t)table->size());
    p = put_double(p, s->clock.time);
    p = put_double(p, s->clock.base);
    p = put_double(p, s->clock.step);
    p = put_double(p, s->clock.count);
    p = put_double(p, s->start_time);
    *p++ = (unsigned char)s->dirty;
    *p++ = (unsigned char)s->needs_setup;
    *p++ = (unsigned char)s->model_ready;
    *p++ = (unsigned char)s->has_error;
    p = put_u32(p, (uint32_t)error);
    memcpy(p, s->error, error);
    p += error;
    for (i = 0; i < table->n_variables; i++)
        p = put_double(p, s->reals[i]);
    for (i = 0; i < table->n_variables; i++)
        p = put_u32(p, (uint32_t)s->ints[i]);
    memcpy(p, s->model, table->size());
}

int fmus_deserialize(const Instance *instance, const unsigned char *bytes, size_t n, State *into, char *why,
                     size_t size)
{
    const FmuTable *table = instance->table;
    size_t token = strlen(table->token), i, error;
    const unsigned char *p;
    Snapshot *s = &into->snapshot;
    FmusText t;
    fmus_text_init(&t, why, size);
    if (n < HEADER || memcmp(bytes, MAGIC, 8) != 0) {
        fmus_text_printf(&t, "the %lu bytes are no FMU state serialized by this FMU (%s)", (unsigned long)n,
                         n < HEADER ? "too few for its header" : "they do not begin with \"" MAGIC "\"");
        return 0;
    }
    if (get_u32(bytes + 8) != FORMAT) {
        fmus_text_printf(&t, "the FMU state is in the serialization format %lu; this FMU reads format %u",
                         (unsigned long)get_u32(bytes + 8), FORMAT);
        return 0;
    }
    if (get_u32(bytes + 12) != token || n < HEADER + token || memcmp(bytes + HEADER, table->token, token) != 0) {
        size_t length = get_u32(bytes + 12) < n - HEADER ? get_u32(bytes + 12) : n - HEADER;
        fmus_text_printf(&t, "the FMU state is one of another FMU or build (token \"%.*s\"), not of this one (%s)",
                         (int)(length < 200 ? length : 200), (const char *)bytes + HEADER, table->token);
        return 0;
    }
    p = bytes + HEADER + token;
    if (n < HEADER + token + 12 + 5 * 8 + 8 || get_u32(p) != table->n_variables ||
        get_u64(p + 4) != (uint64_t)table->size()) {
        fmus_text_printf(&t, "the FMU state of %lu bytes is truncated or corrupt (its layout is not this FMU's)",
                         (unsigned long)n);
        return 0;
    }
    error = get_u32(p + 12 + 5 * 8 + 4);
    if (error >= FMUS_ERROR_SIZE || n != size_with(table, error)) {
        fmus_text_printf(&t, "the FMU state has %lu bytes, a state of this FMU %lu (truncated or corrupt)",
                         (unsigned long)n, (unsigned long)size_with(table, error < FMUS_ERROR_SIZE ? error : 0));
        return 0;
    }
    for (i = 0; i < 4; i++)
        if (p[12 + 5 * 8 + i] > 1) {
            fmus_text_put(&t, "the FMU state is corrupt (a flag is neither 0 nor 1)");
            return 0;
        }
    if (memchr(p + 12 + 5 * 8 + 8, '\0', error) != NULL) {
        fmus_text_put(&t, "the FMU state is corrupt (its error message holds a NUL)");
        return 0;
    }
    p += 12;
    s->clock.time = get_double(p);
    s->clock.base = get_double(p + 8);
    s->clock.step = get_double(p + 16);
    s->clock.count = get_double(p + 24);
    s->start_time = get_double(p + 32);
    p += 40;
    s->dirty = p[0];
    s->needs_setup = p[1];
    s->model_ready = p[2];
    s->has_error = p[3];
    p += 8;
    memcpy(s->error, p, error);
    s->error[error] = '\0';
    p += error;
    for (i = 0; i < table->n_variables; i++, p += 8)
        s->reals[i] = get_double(p);
    for (i = 0; i < table->n_variables; i++, p += 4)
        s->ints[i] = (int)(int32_t)get_u32(p);
    memcpy(s->model, p, table->size());
    return 1;
}
