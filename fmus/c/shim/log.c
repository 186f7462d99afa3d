/* fmus shim: the shim's own messages. They go to the logger the host gave at instantiation
 * (host_log, the version's), whether or not it asked for logging: a refused call must say why.
 * A call with no instance to log through writes to stderr. */
#include <stdio.h>

#include "log.h"
#include "status.h"

static void vlog_to(const Host *host, const char *name, int status, const char *format, va_list args)
{
    char text[2048];
    vsnprintf(text, sizeof text, format, args);
    host_log(host, name, status, text);
}

void log_to(const Host *host, const char *name, int status, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(host, name, status, format, args);
    va_end(args);
}

int refuse(Instance *instance, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    vlog_to(&instance->host, instance->name, FMUS_ERROR, format, args);
    va_end(args);
    return FMUS_ERROR;
}

int unsupported(Instance *instance, const char *function, const char *attribute)
{
    return refuse(instance, "%s: this FMU does not support it (%s is not \"true\" in its "
                  "modelDescription.xml)", function, attribute);
}

int not_an_instance(const char *function, const void *c)
{
    fprintf(stderr, "fmus shim: %s called with %s\n", function,
            c ? "an instance that was freed (or is no instance of this FMU)" : "no instance (NULL)");
    return FMUS_ERROR;
}
