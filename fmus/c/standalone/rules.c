/* fmus standalone: the parameter rules (see rules.h and FmuRule in model.h). */
#include "rules.h"

#include <math.h>
#include <string.h>

#include "../common/pytext.h"
#include "access.h"

/* Whether the rule holds for the values: the library's comparisons (plant/validate.py), so that a
 * value that is no number fails as it does there (the setters never store one). */
static int holds(const FmuTable *table, const FmuRule *rule, const Snapshot *values)
{
    double v = fmus_value(values, table, rule->vr);
    unsigned j;
    switch (rule->kind) {
    case FMUS_RULE_FINITE:
        return isfinite(v);
    case FMUS_RULE_POSITIVE:
        return v > 0.0;
    case FMUS_RULE_NON_NEGATIVE:
        return v >= 0.0;
    case FMUS_RULE_NON_NEGATIVE_INTEGER:
        return v >= 0.0 && isfinite(v) && v == floor(v);
    case FMUS_RULE_AT_MOST:
        return v <= fmus_value(values, table, rule->other);
    case FMUS_RULE_INCREASING:
        for (j = 0; j + 1 < rule->count; j++)
            if (!(fmus_value(values, table, rule->vr + j) < fmus_value(values, table, rule->vr + j + 1)))
                return 0;
        return 1;
    default:
        return 1;
    }
}

/* The value of the field `field` (its name without braces, `n` characters) of `rule`. */
static void put_field(FmusText *t, const FmuTable *table, const FmuRule *rule, const Snapshot *values,
                      const char *field, size_t n)
{
#define IS(name) (n == sizeof(name) - 1 && !strncmp(field, name, n))
    unsigned j;
    if (IS("name")) {
        fmus_text_put(t, rule->name);
    } else if (IS("value")) {
        fmus_put_value(t, table->variables[rule->vr].type, fmus_value(values, table, rule->vr));
    } else if (IS("i")) {
        fmus_text_printf(t, "%u", rule->index);
    } else if (IS("other")) {
        fmus_text_put(t, rule->other_name ? rule->other_name : "");
    } else if (IS("other_value")) {
        fmus_put_value(t, table->variables[rule->other].type, fmus_value(values, table, rule->other));
    } else if (IS("values")) {      /* a Python tuple: (a, b), (a,) */
        fmus_text_put(t, "(");
        for (j = 0; j < rule->count; j++) {
            if (j)
                fmus_text_put(t, ", ");
            fmus_put_value(t, table->variables[rule->vr + j].type, fmus_value(values, table, rule->vr + j));
        }
        fmus_text_put(t, rule->count == 1 ? ",)" : ")");
    }
#undef IS
}

int fmus_check_rules(const FmuTable *table, const Snapshot *values, char *why, size_t size)
{
    size_t i;
    for (i = 0; i < table->n_rules; i++) {
        const FmuRule *rule = &table->rules[i];
        const char *p;
        char one[2] = {0, 0};
        FmusText t;
        if (holds(table, rule, values))
            continue;
        fmus_text_init(&t, why, size);
        for (p = rule->message; *p; p++) {    /* str.format's fields and {{ }} */
            const char *close;
            if ((p[0] == '{' && p[1] == '{') || (p[0] == '}' && p[1] == '}')) {
                one[0] = *p++;
                fmus_text_put(&t, one);
            } else if (p[0] == '{' && (close = strchr(p, '}')) != NULL) {
                put_field(&t, table, rule, values, p + 1, (size_t)(close - p - 1));
                p = close;
            } else {
                one[0] = *p;
                fmus_text_put(&t, one);
            }
        }
        return 0;
    }
    return 1;
}
