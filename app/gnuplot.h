// Safe text for gnuplot scripts (docs/reliability.md, "No code execution from data").
// Everything magsep writes into a gnuplot script that comes from data (a case file, a run
// folder, the command line) goes through app_gp_string: gnuplot expands backticks (shell
// commands) and macros only outside single-quoted strings, and a control character (a newline
// above all) would end the string and the command. Numbers go through app_gp_num.
#ifndef MS_APP_GNUPLOT_H
#define MS_APP_GNUPLOT_H
#include <stdio.h>

/// Writes s as one gnuplot string expression that holds exactly the bytes of s: a single-quoted
/// string ('' stands for '), and where s holds control characters (bytes 0x01-0x1f, 0x7f), the
/// parenthesised concatenation of single-quoted pieces and double-quoted octal escapes ("\012"),
/// which hold nothing else. Usable wherever gnuplot takes a string expression (set output,
/// set title, titles, tic labels, variable assignments).
void app_gp_string(FILE* fp, const char* s);
/// Writes x with printf format "%.*g", or 0 where x is not finite (gnuplot would read "nan" and
/// "inf" as variable names).
void app_gp_num(FILE* fp, double x, int digits);
#endif
