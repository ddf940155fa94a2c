// Reading summary.json back (magsep report, magsep sweep) with jansson (docs/reliability.md).
#ifndef MS_APP_JSON_READ_H
#define MS_APP_JSON_READ_H
#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

/// Largest summary.json read back (bytes); a run writes a few kB.
#define APP_JSON_MAX_BYTES ((size_t)16 << 20)

/// Loads a JSON document from a regular file of at most APP_JSON_MAX_BYTES. NULL on failure,
/// with a message naming the file (and line:column of a syntax error) in err.
json_t* app_json_load(const char* path, char* err, size_t cap);
/// The value at a dotted path with list indices ("capture.wires[0].name"), or NULL.
json_t* app_json_at(json_t* root, const char* path);
/// A scalar as text: strings as they are, integers in decimal, reals in the shortest form that
/// reads back to the same double, true/false. False (and "") for null, absent, objects, lists.
bool app_json_text(const json_t* v, char* buf, size_t cap);
/// A number (integer or real); NaN for null (a non-finite value written by the run), absent
/// or anything else.
double app_json_num(const json_t* v);
#endif
