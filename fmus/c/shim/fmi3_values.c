/* fmus shim: the FMI 3.0 getters, setters and FMU state functions (see fmi3_shim.c). */
#include "fmi3_real.h"
#include "states.h"
#include "values.h"

/* ---------------------------------------------------------------- getters and setters
 * Float64, Int32 and Boolean scalars (nValues == nValueReferences) are answered by the fast path
 * where the attached values allow (see values.h), the others forwarded, their arrays checked
 * (pythonfmu3 reads nValueReferences references and nValues values unchecked). fmi3Boolean is a
 * one-byte bool, the store's Booleans are ints (0 or 1): converted.
 * An instance with attached values is an adapter's, whose variables are all scalars: nValues is
 * nValueReferences. A getter's larger nValues is refused (pythonfmu3 would read past the end of
 * the slave's list of values: a crash for Boolean and String, a Python exception left set for the
 * others), a smaller one fills that many values; a setter's other nValues is refused (the slave
 * would set only as many variables as there are values, and say OK). */
#define GETTER_COUNT(nv, nvr) ((nv) > (nvr))     /* what a scalar-only FMU's getter refuses */
#define SETTER_COUNT(nv, nvr) ((nv) != (nvr))

#define ACCESSOR(name, values_type, fast, bad_count)                           \
    FMUS_EXPORT fmi3Status name(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, \
                                values_type v[], size_t nv)                    \
    {                                                                          \
        Instance *instance = instance_of(c);                                                \
        fmi3Status status;                                                     \
        if (!instance)                                                   \
            return not_an_instance(#name, c);                           \
        if (nv == nvr && (fast))                                               \
            return fmi3OK;                                                     \
        if ((!vr && nvr) || (!v && nv))                                        \
            return refuse(instance, #name ": %s is NULL", !vr && nvr ? "valueReferences" : "values"); \
        if (instance->values.n && bad_count(nv, nvr))                          \
            return refuse(instance, #name ": nValues = %zu for nValueReferences = %zu: every variable " \
                          "of this FMU is a scalar (nValues must be nValueReferences)", nv, nvr); \
        WITH_REPORTED(status, status = real.name(instance->real, vr, nvr, v, nv)); \
        return status;                                                         \
    }

#define VALUES (&instance->values)
ACCESSOR(fmi3GetFloat64, fmi3Float64, fast_get_reals(VALUES, vr, nvr, v), GETTER_COUNT)
ACCESSOR(fmi3GetInt32, fmi3Int32, fast_get_ints(VALUES, KIND_INTEGER, vr, nvr, v), GETTER_COUNT)
ACCESSOR(fmi3GetBoolean, fmi3Boolean, fast_get_bools(VALUES, vr, nvr, v), GETTER_COUNT)
ACCESSOR(fmi3GetInt64, fmi3Int64, 0, GETTER_COUNT)
ACCESSOR(fmi3GetUInt64, fmi3UInt64, 0, GETTER_COUNT)
ACCESSOR(fmi3GetString, fmi3String, 0, GETTER_COUNT)
ACCESSOR(fmi3SetFloat64, const fmi3Float64, fast_set_reals(VALUES, vr, nvr, v), SETTER_COUNT)
ACCESSOR(fmi3SetInt32, const fmi3Int32, fast_set_ints(VALUES, KIND_INTEGER, vr, nvr, v), SETTER_COUNT)
ACCESSOR(fmi3SetBoolean, const fmi3Boolean, fast_set_bools(VALUES, vr, nvr, v), SETTER_COUNT)
ACCESSOR(fmi3SetInt64, const fmi3Int64, 0, SETTER_COUNT)
ACCESSOR(fmi3SetUInt64, const fmi3UInt64, 0, SETTER_COUNT)
ACCESSOR(fmi3SetString, const fmi3String, 0, SETTER_COUNT)

/* ---------------------------------------------------------------- FMU states
 * states.c's (checks, wrappers, the capabilities canGetAndSetFMUState and canSerializeFMUState)
 * around pythonfmu3's. */
static int get_real(void *c, void **s) { return real.fmi3GetFMUState(c, s); }
static int set_real(void *c, void *s) { return real.fmi3SetFMUState(c, s); }
static int free_real(void *c, void **s) { return real.fmi3FreeFMUState(c, s); }
static int size_real(void *c, void *s, size_t *n) { return real.fmi3SerializedFMUStateSize(c, s, n); }
static int serialize_real(void *c, void *s, void *b, size_t n) { return real.fmi3SerializeFMUState(c, s, b, n); }
static int deserialize_real(void *c, const void *b, size_t n, void **s)
{
    return real.fmi3DeserializeFMUState(c, b, n, s);
}

FMUS_EXPORT fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s)
{
    return get_state(c, "fmi3GetFMUState", get_real, s);
}

FMUS_EXPORT fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s)
{
    return set_state(c, "fmi3SetFMUState", set_real, s);
}

FMUS_EXPORT fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s)
{
    return free_state(c, "fmi3FreeFMUState", free_real, s);
}

FMUS_EXPORT fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *size)
{
    Instance *instance = instance_of(c);
    if (!size && instance)   /* pythonfmu3 writes it unchecked */
        return refuse(instance, "fmi3SerializedFMUStateSize: the pointer to the size is NULL");
    return state_size(c, "fmi3SerializedFMUStateSize", size_real, s, size);
}

/* pythonfmu3 copies `size` bytes from the serialized state, however long that is: it gets the
 * state's own size (and a smaller buffer is refused). */
FMUS_EXPORT fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte serializedState[],
                                             size_t size)
{
    size_t needed = 0;
    int status = state_size(c, "fmi3SerializeFMUState", size_real, s, &needed);
    if (status > fmi3Warning)
        return status;
    if (size < needed || (!serializedState && needed))
        return refuse(instance_of(c), "fmi3SerializeFMUState: the buffer (%zu bytes%s) cannot hold the state (%zu "
                      "bytes, fmi3SerializedFMUStateSize)", size, serializedState ? "" : ", NULL", needed);
    return serialize_state(c, "fmi3SerializeFMUState", serialize_real, s, serializedState, needed);
}

FMUS_EXPORT fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte serializedState[], size_t size,
                                               fmi3FMUState *s)
{
    Instance *instance = instance_of(c);
    if (!serializedState && size && instance)
        return refuse(instance, "fmi3DeserializeFMUState: serializedState is NULL");
    return deserialize_state(c, "fmi3DeserializeFMUState", deserialize_real, serializedState, size, s);
}
