/* api/batch_in.h - what the batch files of api/ share (api/batch.c: the definition,
 * api/batch_expand.c: the scenarios it generates, api/batch_search.c: the planner and the
 * metrics, api/batch_table.c: the table and the statistics). Not for other layers. */
#ifndef API_BATCH_IN_H
#define API_BATCH_IN_H

#include "api/batch.h"

#include <stddef.h>

#define API_BATCH_SEED_MAX 9007199254740991.0 /* 2^53 - 1: every integer is exact in JSON */
#define API_BATCH_RUNS_MAX ((double)API_BATCH_MAX_LIMIT)

/* ---- parsing (api/batch.c; the search's part in api/batch_search.c) ---- */

/* Rows of a non-empty string member, of an enum validated only, of a key the code checks
 * (API_SUB) that is required, with what it should be. */
#define BATCH_STR(K, T, M, FL)                                                                     \
  {                                                                                                \
    .key = K, .type = API_T_STR, .flags = API_NONEMPTY | (FL), .unit = "", .off = offsetof(T, M),  \
    .size = sizeof(((T *)0)->M)                                                                    \
  }
#define BATCH_CHECK_ENUM(K, NAMES)                                                                 \
  {                                                                                                \
    .key = K, .type = API_T_ENUM, .flags = API_HAS_DEF, .sdef = NAMES[0], .unit = "",              \
    .off = API_NO_OFF, .names = NAMES, .n_names = (int)(sizeof NAMES / sizeof NAMES[0])            \
  }
#define BATCH_SUB_REQ(K, HINT)                                                                     \
  { .key = K, .type = API_T_OBJECT, .flags = API_REQ, .unit = "", .off = API_NO_OFF, .hint = HINT }
#define BATCH_TABLE(ROWS)                                                                          \
  { .rows = ROWS, .n = (int)(sizeof ROWS / sizeof ROWS[0]), .unknown = "unknown member" }

typedef struct api_batch_pctx {
  api_errors *e;
  api_batch *b;
  double limit; /* runs allowed */
  int bad;      /* an item of an array failed */
} api_batch_pctx;

/* src cut to n - 1 bytes into dst (snprintf "%s" here trips gcc's -Wrestrict under
 * -fsanitize=address: it cannot tell two members of one struct apart). */
void api_batch_copy_name(char *dst, size_t n, const char *src);
/* Member key of the object at at after a walk that began with e->n == n0: 1 present and valid
 * (stored), 0 absent (it NULL), -1 invalid (an error at at/key). */
int api_batch_has(const api_errors *e, int n0, const char *at, const cJSON *it, const char *key);
/* The search object s at /search into c->b (objective, parameters, constraints, budget). 0 or
 * -1 with errors. */
int api_batch_parse_search(api_batch_pctx *c, const cJSON *s);

/* ---- the rest ---- */

/* v rounded to 15 significant digits: the value JSON text carries exactly. */
double api_batch_round15(double v);
/* The index into axis a's values of a sweep cell (row-major, the last axis fastest; zipped
 * axes share the cell's index). */
int api_batch_axis_index(const api_batch *b, int cell, int a);
/* /seed of a scenario document (0 when absent or negative). */
unsigned long long api_batch_base_seed(const cJSON *doc);
/* Sets the search parameters x[0..n_params-1] at their pointers in doc. */
void api_batch_set_params(const api_batch *b, cJSON *doc, const double *x);
/* Validates every scenario the parsed batch b generates (the base with the overrides; each
 * axis value alone, then every cell; a search's start, bounds and corners), adding errors
 * that name the batch pointer and the scenario's first error. */
void api_batch_check_scenarios(const api_batch *b, api_errors *errs);

#endif
