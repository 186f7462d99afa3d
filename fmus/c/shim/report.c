/* fmus shim: the status the Python slave reports (see report.h). */
#include "report.h"

FMUS_THREAD_LOCAL int shim_reported;

FMUS_EXPORT void fmus_report_status(int status)
{
    if (status > shim_reported)
        shim_reported = status;
}
