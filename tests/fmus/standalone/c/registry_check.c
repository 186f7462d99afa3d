/* The registry's promises (fmus/c/common/registry.h), checked from four threads at once.
 *
 * Prints one line per check that fails and exits 1 then; 0 and "ok" if all hold. */
#include "../../../../fmus/c/common/registry.h"

#include <stdio.h>
#include <stdlib.h>

#define THREADS 4
#define ROUNDS 20000

static FmusRegistry registry = FMUS_REGISTRY_INIT;
static FmusRegistry other = FMUS_REGISTRY_INIT;
static int failures;

static void check(int holds, const char *what)
{
    if (!holds) {
        printf("FAILED: %s\n", what);
        failures++;
    }
}

/* Each thread takes handles, checks that each is its own and live, and frees them again. */
static void *churn(void *seed)
{
    int mine[8], i, r;
    FmusHandle *handles[8];
    for (r = 0; r < ROUNDS; r++) {
        for (i = 0; i < 8; i++) {
            mine[i] = (int)(size_t)seed * 1000 + i;
            handles[i] = fmus_handle_new(&registry, i % 2 ? FMUS_LIVE_STATE : FMUS_LIVE_INSTANCE, &mine[i]);
            if (!handles[i])
                return (void *)1;
        }
        for (i = 0; i < 8; i++) {
            unsigned magic = i % 2 ? FMUS_LIVE_STATE : FMUS_LIVE_INSTANCE;
            if (fmus_handle_object(&registry, handles[i], magic) != &mine[i])
                return (void *)2;
        }
        for (i = 0; i < 8; i++)
            fmus_handle_free(&registry, handles[i]);
    }
    return NULL;
}

#ifdef _WIN32
static DWORD WINAPI run(LPVOID seed) { return churn(seed) ? 1 : 0; }
#else
static void *run(void *seed) { return churn(seed); }
#endif

int main(void)
{
    int object = 7, result = 0;
    unsigned char junk[64] = {0};
    FmusHandle *a = fmus_handle_new(&registry, FMUS_LIVE_INSTANCE, &object), *b;
    size_t i;

    check(fmus_handle_object(&registry, a, FMUS_LIVE_INSTANCE) == &object, "a new handle is live");
    check(!fmus_handle_object(&registry, a, FMUS_LIVE_STATE), "an instance handle is no state handle");
    check(!fmus_handle_object(&other, a, FMUS_LIVE_INSTANCE), "a handle of another registry is foreign");
    check(!fmus_handle_object(&registry, NULL, FMUS_LIVE_INSTANCE), "NULL is no handle");
    check(!fmus_handle_object(&registry, junk, FMUS_LIVE_INSTANCE), "readable junk is no handle");
    fmus_handle_free(&registry, a);
    check(a->magic == FMUS_DEAD, "a freed handle is dead (and its memory still readable)");
    check(!fmus_handle_object(&registry, a, FMUS_LIVE_INSTANCE), "a freed handle is not live");
    b = fmus_handle_new(&registry, FMUS_LIVE_STATE, &object);
    check(b == a, "a freed handle is reused, not returned to malloc");
    fmus_handle_free(&registry, b);
    fmus_handle_free(&registry, NULL);

    {
#ifdef _WIN32
        HANDLE threads[THREADS];
        for (i = 0; i < THREADS; i++)
            threads[i] = CreateThread(NULL, 0, run, (LPVOID)(i + 1), 0, NULL);
        for (i = 0; i < THREADS; i++) {
            DWORD code = 0;
            WaitForSingleObject(threads[i], INFINITE);
            GetExitCodeThread(threads[i], &code);
            result |= (int)code;
            CloseHandle(threads[i]);
        }
#else
        pthread_t threads[THREADS];
        for (i = 0; i < THREADS; i++)
            pthread_create(&threads[i], NULL, run, (void *)(i + 1));
        for (i = 0; i < THREADS; i++) {
            void *code = NULL;
            pthread_join(threads[i], &code);
            result |= code != NULL;
        }
#endif
    }
    check(result == 0, "handles taken and freed from four threads at once stay their owners'");
    {
        size_t n = 0;
        for (a = registry.free; a; a = a->next_free)
            n++;
        check(n <= THREADS * 8 + 1, "the free list holds no more handles than were ever live at once");
    }
    if (!failures)
        printf("ok\n");
    return failures ? 1 : 0;
}
