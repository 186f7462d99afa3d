/* fmus shim: the status the Python slave reports during a call (the statuses: common/status.h).
 *
 * pythonfmu maps a Python exception to fmi2Fatal and has no other way to return a status: during
 * an FMI call the slave calls fmus_report_status (fmus/runtime/status.py), and the shim returns
 * the worse of that and the real library's result. The report lives in a thread-local variable:
 * pythonfmu runs Python on the calling thread, so the report and the call meet. */
#ifndef FMUS_SHIM_REPORT_H
#define FMUS_SHIM_REPORT_H

#include "platform.h"
#include "status.h"

/* The worst status reported by Python during the current call on this thread. */
extern FMUS_THREAD_LOCAL int shim_reported;

FMUS_EXPORT void fmus_report_status(int status);

/* Call `call` (which assigns `status`, of the version's status type) with the reported status
 * merged into its result. */
#define WITH_REPORTED(status, call)                                            \
    do {                                                                       \
        int outer_ = shim_reported;                                            \
        shim_reported = FMUS_OK;                                               \
        call;                                                                  \
        if (shim_reported > (int)(status) && (int)(status) < FMUS_FATAL)       \
            status = shim_reported;                                            \
        shim_reported = outer_;                                                \
    } while (0)

#endif /* FMUS_SHIM_REPORT_H */
