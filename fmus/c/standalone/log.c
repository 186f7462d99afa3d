/* fmus standalone: the messages of an instance (see log.h). */
#include "log.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "../common/pytext.h"

/* The names a message may be logged in: the table's categories, then logAll (the adapter base's
 * category for a status without its own), "cppfmu" and "" (pythonfmu's). */
size_t fmus_log_names(const FmuTable *table)
{
    return table->n_log_categories + 3;
}

static const char *known(const FmuTable *table, size_t i)
{
    static const char *const more[] = {"logAll", "cppfmu", ""};
    return i < table->n_log_categories ? table->log_categories[i] : more[i - table->n_log_categories];
}

/* Whether a message in `category` reaches the host (logging on or not aside). */
static int in_categories(const Instance *instance, const char *category)
{
    size_t i;
    if (instance->all_categories)
        return 1;
    for (i = 0; i < fmus_log_names(instance->table); i++)
        if (!strcmp(known(instance->table, i), category))
            return instance->category_on[i];
    return 0;
}

int fmus_set_debug_logging(Instance *instance, const char *function, int on, size_t n,
                           const char *const categories[])
{
    size_t i, j;
    for (i = 0; i < n && categories && categories[i]; i++)
        ;
    if (i < n)
        return fmus_refuse(instance, "%s: categories (or one of them) is NULL", function);
    instance->logging_on = on != 0;
    instance->all_categories = n == 0;
    for (i = 0; i < fmus_log_names(instance->table); i++) {
        instance->category_on[i] = 0;
        for (j = 0; j < n; j++)
            if (!strcmp(known(instance->table, i), categories[j]))
                instance->category_on[i] = 1;
    }
    return FMUS_OK;
}

void fmus_log_slave(Instance *instance, int status, const char *message)
{
    static const char *const names[] = {"logStatusOk", "logStatusWarning", "logStatusDiscard", "logStatusError",
                                        "logStatusFatal"};
    const char *category = status >= 0 && status <= 4 ? names[status] : "logAll";
    char text[FMUS_TEXT_SIZE], escaped[2 * FMUS_TEXT_SIZE];
    size_t i;
    FmusText t;
    for (i = 0; i < instance->table->n_log_categories && strcmp(instance->table->log_categories[i], category); i++)
        ;
    if (i == instance->table->n_log_categories)
        category = "logAll";
    if ((instance->version == 2 && !instance->logging_on) || !in_categories(instance, category))
        return;
    fmus_text_init(&t, text, sizeof text);
    fmus_text_put(&t, instance->table->model_identifier);
    fmus_text_put(&t, " ");
    fmus_text_repr(&t, instance->name);
    fmus_text_put(&t, ": ");
    fmus_text_put(&t, message);
    fmus_escape_percent(text, escaped, sizeof escaped);   /* as the base does, in both versions */
    instance->emit(instance, status, category, escaped);
}

void fmus_log_library(Instance *instance, int status, const char *category, const char *message)
{
    if (instance->logging_on && in_categories(instance, category))
        instance->emit(instance, status, category, message);
}

int fmus_refuse(Instance *instance, const char *format, ...)
{
    char text[FMUS_TEXT_SIZE], escaped[2 * FMUS_TEXT_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    if (instance->version == 2) {   /* FMI 2.0's logger takes a format */
        fmus_escape_percent(text, escaped, sizeof escaped);
        instance->emit(instance, FMUS_ERROR, "logStatusError", escaped);
    } else {
        instance->emit(instance, FMUS_ERROR, "logStatusError", text);
    }
    if (FMUS_ERROR > instance->reported)
        instance->reported = FMUS_ERROR;
    return FMUS_ERROR;
}

void fmus_log_to_stderr(const FmuTable *table, const char *format, ...)
{
    char text[FMUS_TEXT_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    fprintf(stderr, "%s: %s\n", table->model_identifier, text);
}

void fmus_escape_percent(const char *text, char *out, size_t size)
{
    size_t i, j = 0;
    if (!size)
        return;
    for (i = 0; text[i] && j + 2 < size; i++) {
        if (text[i] == '%')
            out[j++] = '%';
        out[j++] = text[i];
    }
    out[j] = '\0';
}
