/* fmus standalone: the library's parameter rules (FmuTable.rules, from the parameter dataclass's
 * RULES), checked before the model is set up, as the dataclass checks them when the Python
 * adapter builds it: in order, the first that fails reported with its message. */
#ifndef FMUS_STANDALONE_RULES_H
#define FMUS_STANDALONE_RULES_H

#include <stddef.h>

#include "instance.h"
#include "../common/platform.h"

FMUS_INTERNAL_BEGIN

/* 1 if the parameter values in `values` satisfy every rule of `table`; else 0 and the first
 * failing rule's message, its fields filled in, in `why`. */
int fmus_check_rules(const FmuTable *table, const Snapshot *values, char *why, size_t size);

FMUS_INTERNAL_END

#endif /* FMUS_STANDALONE_RULES_H */
