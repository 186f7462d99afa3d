/* fmus standalone: the messages of an instance, and which of them reach the host.
 *
 * Three kinds, as the pythonfmu FMUs give them:
 *   - the adapter base's (fmus_log_slave): "<ModelName> '<instance>': <message>", '%' doubled
 *     (the base writes them for a logger that takes a format), category logStatusError (or the
 *     status's) if the FMU declares it, else logAll. pythonfmu passes them on only while logging
 *     is on (loggingOn, fmi2SetDebugLogging); pythonfmu3 regardless of it, as it logs messages
 *     that are not debug messages. Both only in the categories set (all if none was given);
 *   - pythonfmu's own, of the functions it does not implement (fmus_log_library, FMI 2.0): while
 *     logging is on, in their category ("cppfmu", or none);
 *   - the shim's (fmus_refuse): a call refused before the adapter could see it (a NULL pointer,
 *     nValues, a capability, a function this FMU has not), always, category logStatusError.
 * Without an instance (a freed or foreign handle, fmiXInstantiate without a logger) a message
 * goes to stderr, naming the FMU.
 */
#ifndef FMUS_STANDALONE_LOG_H
#define FMUS_STANDALONE_LOG_H

#include <stddef.h>

#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* How many category names an instance keeps a flag of (Instance.category_on). */
size_t fmus_log_names(const FmuTable *table);

void fmus_log_slave(Instance *instance, int status, const char *message);
void fmus_log_library(Instance *instance, int status, const char *category, const char *message);
/* Log the message `format` ... (printf: no floating conversions) as the shim does; FMUS_ERROR. */
int fmus_refuse(Instance *instance, const char *format, ...);
void fmus_log_to_stderr(const FmuTable *table, const char *format, ...);
/* `text` with each '%' doubled (a printf format that prints `text`, for FMI 2.0's logger), into `out`. */
void fmus_escape_percent(const char *text, char *out, size_t size);

/* fmiXSetDebugLogging `function`: logging on or off, in the categories given (n 0: in all);
 * FMUS_OK, or the refusal of a NULL array or category. The categories are not checked against
 * the table: pythonfmu accepts any name, and logs none of its messages in a category it does
 * not know. */
int fmus_set_debug_logging(Instance *instance, const char *function, int on, size_t n,
                           const char *const categories[]);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_LOG_H */
