/* fmus common: what the C of both FMU runtimes needs from the platform, for gcc and clang on Linux
 * and macOS, mingw-w64 and MSVC.
 *
 *   FMUS_EXPORT            a function of the library's interface (the FMI functions, the shim's)
 *   FMUS_MODEL_EXPORT      a model function the pythonfmu FMUs' twins load with ctypes: exported
 *                          where FMUS_TWIN is defined (the twin's build), else hidden, so that a
 *                          standalone FMU exports only FMI's functions
 *   FMUS_PORTABLE_GLIBC    (the shipped Linux binary of a standalone FMU, linked with libm) exp and
 *                          pow of the symbol version every glibc since 2.2.5 has, not the one
 *                          glibc 2.29 added (the same functions there, without the old error
 *                          handling's wrapper): the binary loads on glibc 2.14 and newer (RHEL 7
 *                          and 8, Debian 10), not 2.29 and newer only
 *   FMUS_INTERNAL_BEGIN, FMUS_INTERNAL_END
 *                          around the declarations of a header: what they declare is hidden (gcc
 *                          and clang on ELF and Mach-O), so that a standalone FMU built from its
 *                          sources with any flags exports only FMI's functions, and two FMUs a
 *                          host loads into one global scope cannot take each other's functions;
 *                          a DLL exports only what is marked dllexport anyway
 *   FmusMutex, FMUS_MUTEX_INIT, fmus_lock, fmus_unlock
 *                          a mutex with static initialisation: pthread on POSIX, an SRWLOCK on
 *                          Windows (KERNEL32 only: no winpthread)
 *   FMUS_THREAD_LOCAL      thread-local storage: __thread with gcc and clang (mingw-w64's
 *                          win32 thread model keeps it in KERNEL32's TLS; its posix model would
 *                          link winpthread, which the DLL import test catches), __declspec(thread)
 *                          with MSVC (gcc ignores that attribute on mingw, silently)
 *
 * C99; nothing is defined in a compilation unit, so every unit may include it.
 */
#ifndef FMUS_COMMON_PLATFORM_H
#define FMUS_COMMON_PLATFORM_H

#if defined(_WIN32)
#ifndef WIN32_LEAN_AND_MEAN
#define WIN32_LEAN_AND_MEAN
#endif
#include <windows.h>
#define FMUS_EXPORT __declspec(dllexport)
typedef SRWLOCK FmusMutex;
#define FMUS_MUTEX_INIT SRWLOCK_INIT
#define fmus_lock(mutex) AcquireSRWLockExclusive(mutex)
#define fmus_unlock(mutex) ReleaseSRWLockExclusive(mutex)
#else
#include <pthread.h>
#if defined(__GNUC__)
#define FMUS_EXPORT __attribute__((visibility("default")))
#else
#define FMUS_EXPORT
#endif
typedef pthread_mutex_t FmusMutex;
#define FMUS_MUTEX_INIT PTHREAD_MUTEX_INITIALIZER
#define fmus_lock(mutex) pthread_mutex_lock(mutex)
#define fmus_unlock(mutex) pthread_mutex_unlock(mutex)
#endif

#if defined(_MSC_VER) && !defined(__clang__)
#define FMUS_THREAD_LOCAL __declspec(thread)
#else
#define FMUS_THREAD_LOCAL __thread
#endif

#if defined(__GNUC__) && !defined(_WIN32)
#define FMUS_HIDDEN __attribute__((visibility("hidden")))
#define FMUS_INTERNAL_BEGIN _Pragma("GCC visibility push(hidden)")
#define FMUS_INTERNAL_END _Pragma("GCC visibility pop")
#else
#define FMUS_HIDDEN
#define FMUS_INTERNAL_BEGIN
#define FMUS_INTERNAL_END
#endif

#if defined(FMUS_PORTABLE_GLIBC) && defined(__GLIBC__) && defined(__x86_64__)
__asm__(".symver exp,exp@GLIBC_2.2.5");
__asm__(".symver pow,pow@GLIBC_2.2.5");
#endif

#ifdef FMUS_TWIN
#define FMUS_MODEL_EXPORT FMUS_EXPORT
#else
#define FMUS_MODEL_EXPORT FMUS_HIDDEN
#endif

#endif /* FMUS_COMMON_PLATFORM_H */
