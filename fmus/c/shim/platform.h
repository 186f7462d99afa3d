/* fmus shim: what the compiler gives (the shim is built for Linux with gcc or clang only). */
#ifndef FMUS_SHIM_PLATFORM_H
#define FMUS_SHIM_PLATFORM_H

#include <pthread.h>

#define FMUS_EXPORT __attribute__((visibility("default")))
#define FMUS_THREAD_LOCAL __thread

typedef pthread_mutex_t FmusMutex;
#define FMUS_MUTEX_INITIALIZER PTHREAD_MUTEX_INITIALIZER
#define fmus_lock(mutex) pthread_mutex_lock(mutex)
#define fmus_unlock(mutex) pthread_mutex_unlock(mutex)

#endif /* FMUS_SHIM_PLATFORM_H */
