// Safe text for gnuplot scripts: see gnuplot.h. gnuplot 5 documentation, "Syntax: quotes" and
// "Substitution": backquote and macro substitution are not done inside single-quoted strings,
// and '' is the only escape there; double-quoted strings take backslash escapes, among them
// octal "\ooo".
#include "gnuplot.h"

#include <math.h>
#include <stdbool.h>

static bool is_ctrl(unsigned char c) { return c < 0x20 || c == 0x7f; }

void app_gp_string(FILE* fp, const char* s)
{
    bool ctrl = false;
    for (const unsigned char* p = (const unsigned char*)s; *p; p++) ctrl = ctrl || is_ctrl(*p);
    if (ctrl) fputc('(', fp);
    fputc('\'', fp);
    for (const unsigned char* p = (const unsigned char*)s; *p; p++) {
        if (is_ctrl(*p)) {
            fprintf(fp, "' . \"\\%03o\" . '", (unsigned)*p); // only digits and a backslash inside "..."
            continue;
        }
        if (*p == '\'') fputc('\'', fp);
        fputc(*p, fp);
    }
    fputc('\'', fp);
    if (ctrl) fputc(')', fp);
}

void app_gp_num(FILE* fp, double x, int digits) { fprintf(fp, "%.*g", digits, isfinite(x) ? x : 0.0); }
