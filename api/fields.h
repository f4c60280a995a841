/* api/fields.h - the field engine of the JSON contracts (scenario, design, statics).
 *
 * Every JSON object kind is a const table of rows {key, type, flags, bounds, default, unit,
 * offset of the member in a target struct, scale, enum names, child table}, after Redis'
 * standardConfig. One walker checks an object against its table: unknown and duplicate keys,
 * types, finiteness, bounds, required keys; it builds every error text from the row (bound
 * and unit) with the member's JSON pointer (RFC 6901) and stores valid values at the row's
 * offset (times its scale: degrees -> radians). A row of type API_T_OBJECT with a child
 * table is walked into the member at its offset after the scalars, in table order; a row
 * without one is left to the caller (found[] says where it is). Arrays of objects and of
 * numbers are one call each (api_fields_array, api_fields_vec). A table may take the rows of
 * a shared table (api/fields_sim.c: hull, aero, fin, wind, material) as its base, all of
 * them or those of a mask, so one sim field has one bound in every contract.
 * No globals; the errors go to the caller's api_errors.
 */
#ifndef API_FIELDS_H
#define API_FIELDS_H

#include <stddef.h>

#include <cjson/cJSON.h>

#include "sim/consts.h"

#define API_MAX_ERRORS  64
#define API_POINTER_MAX 160 /* bytes of a JSON pointer, with its NUL */

typedef struct api_error {
  char pointer[API_POINTER_MAX]; /* JSON pointer of the offending value, e.g. "/lines/2/length_m" */
  char message[288];             /* what is wrong, with the bound and unit, e.g. "must be > 0 m" */
} api_error;

typedef struct api_errors {
  int n;         /* errors stored (<= API_MAX_ERRORS) */
  int truncated; /* 1 when more errors were found than stored */
  api_error items[API_MAX_ERRORS];
} api_errors;

/* Adds an error (printf-style message). */
void api_errors_add(api_errors *e, const char *pointer, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* JSON pointers (RFC 6901) built into out (API_POINTER_MAX bytes): base + "/" + key with
 * '~' and '/' escaped, or base + "/" + i; truncated safely. */
void api_pointer_key(char *out, const char *base, const char *key);
void api_pointer_index(char *out, const char *base, int i);

/* Row types: where the value is stored and how it is checked. */
typedef enum {
  API_T_NUM,        /* double (JSON value * scale) */
  API_T_INT,        /* int, integral */
  API_T_LONG,       /* long, integral */
  API_T_U64,        /* unsigned long long, integral */
  API_T_BOOL,       /* int 0/1 */
  API_T_STR,        /* char[size], free text of at most size-1 bytes */
  API_T_NAME,       /* char[size], 1..size-1 of [A-Za-z0-9_-] */
  API_T_ENUM,       /* int index into names ("" names are not accepted) */
  API_T_INTEGRATOR, /* const sim_integrator_type * (sim/integrate.h's list) */
  API_T_OBJECT      /* an object (child table) or a value the caller checks itself */
} api_type;

enum {
  API_LO_OPEN = 1,  /* the lower bound is excluded */
  API_HI_OPEN = 2,  /* the upper bound is excluded */
  API_REQ = 4,      /* the key must be present */
  API_HAS_DEF = 8,  /* def (or sdef) is the documented default */
  API_NONEMPTY = 16 /* API_T_STR: at least one character */
};
#define API_NO_OFF ((size_t)-1) /* validate only: not stored */

struct api_table;

typedef struct api_row {
  const char *key;
  api_type type;
  int flags;
  double lo, hi;                 /* bounds (JSON unit) of numbers and integers */
  double def;                    /* documented default (JSON unit) when API_HAS_DEF */
  const char *sdef;              /* documented default of strings and enums, or NULL */
  const char *unit;              /* "-" dimensionless, "" for non-numbers */
  size_t off;                    /* member offset in the target, API_NO_OFF = validate only */
  double scale;                  /* stored value = JSON value * scale (0 = 1) */
  const char *const *names;      /* API_T_ENUM */
  int n_names;                   /* API_T_ENUM */
  size_t size;                   /* API_T_STR, API_T_NAME: buffer size including the NUL */
  const struct api_table *child; /* API_T_OBJECT: walked into the member at off, or NULL */
  /* API_T_OBJECT: checks the member it (at ptr) itself and stores into the table's target */
  void (*handler)(api_errors *e, const cJSON *it, const char *ptr, void *target);
  const char *hint; /* what a missing required key should be: "is required: <hint>", or NULL */
} api_row;

/* A table: its own rows, after those of an optional base table (a shared one of
 * api/fields_sim.c) whose target sits at base_off in this table's target. base_mask[i] is
 * 0 to leave base row i out, API_IN to take it as it is, API_IN_REQ to take it as required
 * (NULL: all as they are). Row indices of found[] and of api_table_row: the base
 * rows first (0 .. base->n-1, masked ones included as gaps), then the own rows. */
typedef struct api_table {
  const api_row *rows;
  int n;
  const struct api_table *base;
  size_t base_off;
  const unsigned char *base_mask;
  const char *unknown; /* the error of a key not in the table ("unknown key" when NULL) */
} api_table;

enum { API_IN = 1, API_IN_REQ = 3 };

#define API_TABLE(ROWS)                                                                            \
  { .rows = ROWS, .n = (int)(sizeof ROWS / sizeof ROWS[0]) }
#define API_FOUND_MAX 64 /* rows of one table, base included (limit) */

/* Rows of t (base included); api_table_row returns row i, NULL for a masked or missing one,
 * and *off the offset to add to the row's off (the base's place). */
int api_table_size(const api_table *t);
const api_row *api_table_row(const api_table *t, int i, size_t *off);
/* 1 when row i of t is required (its API_REQ flag or the base mask's API_IN_REQ) */
int api_table_required(const api_table *t, int i);

/* Row-building macros: a number, a number in degrees stored in radians, an integer, a
 * boolean, an enum, a member left to the caller, a sub-object with its child table, a name
 * (char array member), a validated string not stored, a member with its own handler. */
#define API_NUM(K, T, M, FL, L, H, D, U)                                                           \
  {                                                                                                \
    .key = K, .type = API_T_NUM, .flags = (FL), .lo = L, .hi = H, .def = D, .unit = U,             \
    .off = offsetof(T, M)                                                                          \
  }
#define API_DEG(K, T, M, FL, L, H, D)                                                              \
  {                                                                                                \
    .key = K, .type = API_T_NUM, .flags = (FL), .lo = L, .hi = H, .def = D, .unit = "deg",         \
    .off = offsetof(T, M), .scale = SIM_DEG                                                        \
  }
#define API_INTR(K, TY, T, M, FL, L, H, D)                                                         \
  {                                                                                                \
    .key = K, .type = TY, .flags = (FL), .lo = L, .hi = H, .def = D, .unit = "-",                  \
    .off = offsetof(T, M)                                                                          \
  }
#define API_BOOL(K, T, M, FL, D)                                                                   \
  { .key = K, .type = API_T_BOOL, .flags = (FL), .def = D, .unit = "", .off = offsetof(T, M) }
#define API_ENUM(K, T, M, FL, NAMES, N, SD)                                                        \
  {                                                                                                \
    .key = K, .type = API_T_ENUM, .flags = (FL), .sdef = SD, .unit = "", .off = offsetof(T, M),    \
    .names = NAMES, .n_names = N                                                                   \
  }
#define API_SUB(K, FL)                                                                             \
  { .key = K, .type = API_T_OBJECT, .flags = (FL), .unit = "", .off = API_NO_OFF }
#define API_CHILD(K, FL, T, M, TABLE)                                                              \
  {                                                                                                \
    .key = K, .type = API_T_OBJECT, .flags = (FL), .unit = "", .off = offsetof(T, M),              \
    .child = &(TABLE)                                                                              \
  }
#define API_NAMEF(K, T, M, FL)                                                                     \
  {                                                                                                \
    .key = K, .type = API_T_NAME, .flags = (FL), .unit = "", .off = offsetof(T, M),                \
    .size = sizeof(((T *)0)->M)                                                                    \
  }
#define API_STRF(K, FL, SIZE)                                                                      \
  { .key = K, .type = API_T_STR, .flags = (FL), .unit = "", .off = API_NO_OFF, .size = SIZE }
/* a sub-object whose rows are members of this table's own target */
#define API_CHILD_SAME(K, FL, TABLE)                                                               \
  { .key = K, .type = API_T_OBJECT, .flags = (FL), .unit = "", .off = 0, .child = &(TABLE) }
#define API_HANDLER(K, FL, FN)                                                                     \
  { .key = K, .type = API_T_OBJECT, .flags = (FL), .unit = "", .off = API_NO_OFF, .handler = FN }

/* Shortest exact-enough text for a number: 1e5 rather than 100000, 0.001, 1e-9. */
void api_fmt_num(char *buf, size_t len, double v);
/* "a string", "a number", ..., "an object" */
const char *api_type_name(const cJSON *it);
/* 1 when s is 1..max characters of A-Z a-z 0-9 _ - */
int api_is_name(const char *s, size_t max);
/* Appends s to buf (len bytes) with sep before it unless buf is empty. */
void api_append(char *buf, size_t len, const char *sep, const char *s);

/* Parses the JSON text (len bytes, need not be NUL-terminated) strictly: syntax errors, data
 * after the value, control characters and escaped NULs (which cJSON lets through) are
 * reported at "" with the byte, line and column. Returns the tree (cJSON_Delete) or NULL. */
cJSON *api_fields_parse_json(const char *text, size_t len, api_errors *e);

/* Checks one value against row f and stores it at f->off in dst (unless API_NO_OFF). Bounds
 * of numbers may be infinite: an unbounded side is left out of the error text. */
void api_fields_value(api_errors *e, const api_row *f, const cJSON *it, const char *ptr, void *dst);

/* Walks the object obj (at ptr) against t into dst: unknown and duplicate keys, scalar
 * members, required keys, then the child tables and handlers in row order. found[i]
 * (api_table_size(t) entries) is the member of row i or NULL. Returns 0, or -1 (one error) when obj
 * is not an object. */
int api_fields_object(api_errors *e, const cJSON *obj, const char *ptr, const api_table *t,
                      void *dst, const cJSON **found);

/* Members of an array, stopping past cap. */
int api_fields_count(const cJSON *arr, int cap);

/* An array of min..max items at ptr, each given to each(user, item, pointer, i) in order
 * (each NULL: only the check; api_fields_each then walks it once the storage is ready).
 * A wrong type or count is one error "must be an array of <count> <what>[; got ...]".
 * Returns the count, or -1 after that error. */
typedef void (*api_each_fn)(void *user, const cJSON *item, const char *ptr, int i);
int api_fields_array(api_errors *e, const cJSON *arr, const char *ptr, int min, int max,
                     const char *what, api_each_fn each, void *user);

/* api_fields_value with the bounds lo..hi of numbers in place of f's (a limit known only at
 * run time, e.g. the service's runs per batch); 1 when the value is valid (and stored). */
int api_fields_value_in(api_errors *e, const api_row *f, double lo, double hi, const cJSON *it,
                        const char *ptr, void *dst);

/* each(user, item, pointer, i) for the first n items of arr (pointer ptr/i) */
void api_fields_each(const cJSON *arr, const char *ptr, int n, api_each_fn each, void *user);

/* An array of exactly n numbers at ptr, element i checked against rows[i] into v[i]; a wrong
 * shape is the one error "must be <shape>". Returns 0 or -1 on a wrong shape. */
int api_fields_vec(api_errors *e, const cJSON *arr, const char *ptr, int n, const api_row *rows,
                   const char *shape, double *v);

#endif
