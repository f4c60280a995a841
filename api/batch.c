/* api/batch.c - batch definitions: parsing, validation, expansion, the search planner,
 * metrics, the table and the statistics (see api/batch.h). */
#include "api/batch.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/file.h"

/* Messages nest a scenario error inside a batch one; they are cut at the api_error size on
 * purpose (snprintf), which GCC would otherwise warn about at every nesting. */
#pragma GCC diagnostic ignored "-Wformat-truncation"

const char *const api_batch_kind_names[3] = {"sweep", "monte_carlo", "search"};
const char *const api_batch_state_names[5] = {"pending", "running", "succeeded", "failed",
                                              "cancelled"};

#define SEED_MASK     ((1ULL << 49) - 1ULL) /* < 1e15: prints exactly in 15 digits */
#define EXAMPLE_MAX   ((size_t)64 << 20)
#define CELL_ERRS_MAX 8 /* cells reported before validation stops */

/* ---- JSON pointers ---- */

/* Next reference token of p (after its '/') into tok, unescaped; returns the rest or NULL. */
static const char *pointer_token(const char *p, char *tok, size_t n) {
  if (*p != '/') return NULL;
  p++;
  size_t k = 0;
  while (*p && *p != '/') {
    char c = *p++;
    if (c == '~') {
      if (*p == '0')
        c = '~';
      else if (*p == '1')
        c = '/';
      else
        return NULL;
      p++;
    }
    if (k + 1 < n) tok[k++] = c;
  }
  tok[k] = '\0';
  return p;
}

static int array_index(const char *tok, int size) {
  if (!tok[0] || strlen(tok) > 9) return -1;
  for (const char *c = tok; *c; c++)
    if (!isdigit((unsigned char)*c)) return -1;
  if (tok[0] == '0' && tok[1]) return -1;
  int i = atoi(tok);
  return i < size ? i : -1;
}

cJSON *api_json_pointer_get(const cJSON *doc, const char *pointer) {
  const cJSON *cur = doc;
  const char *p = pointer;
  char tok[API_POINTER_MAX];
  while (cur && *p) {
    p = pointer_token(p, tok, sizeof tok);
    if (!p) return NULL;
    if (cJSON_IsObject(cur)) {
      cur = cJSON_GetObjectItemCaseSensitive(cur, tok);
    } else if (cJSON_IsArray(cur)) {
      int i = array_index(tok, cJSON_GetArraySize(cur));
      cur = i < 0 ? NULL : cJSON_GetArrayItem(cur, i);
    } else {
      return NULL;
    }
  }
  return (cJSON *)(size_t)cur; /* the document is the caller's to modify */
}

int api_json_pointer_set(cJSON *doc, const char *pointer, cJSON *value, char *why, size_t n) {
  if (!pointer[0] || pointer[0] != '/') {
    snprintf(why, n, "must be a JSON pointer into the scenario (RFC 6901), e.g. /seed");
    cJSON_Delete(value);
    return -1;
  }
  if (value && value->string && !(value->type & cJSON_StringIsConst)) {
    cJSON_free(value->string); /* a duplicated member keeps its old key */
    value->string = NULL;
  }
  cJSON *cur = doc;
  const char *p = pointer;
  char tok[API_POINTER_MAX];
  char at[API_POINTER_MAX] = "";
  for (;;) {
    p = pointer_token(p, tok, sizeof tok);
    if (!p) {
      snprintf(why, n, "%s is not a valid JSON pointer (a '~' must be ~0 or ~1)", pointer);
      cJSON_Delete(value);
      return -1;
    }
    int last = *p == '\0';
    if (cJSON_IsObject(cur)) {
      cJSON *next = cJSON_GetObjectItemCaseSensitive(cur, tok);
      if (last) {
        if (next)
          cJSON_ReplaceItemInObjectCaseSensitive(cur, tok, value);
        else
          cJSON_AddItemToObject(cur, tok, value);
        return 0;
      }
      if (!next) {
        snprintf(why, n, "%s does not resolve in the base scenario: no member '%s' in %s", pointer,
                 tok, at[0] ? at : "the top level");
        cJSON_Delete(value);
        return -1;
      }
      cur = next;
    } else if (cJSON_IsArray(cur)) {
      int i = array_index(tok, cJSON_GetArraySize(cur));
      if (i < 0) {
        snprintf(why, n, "%s does not resolve in the base scenario: %s has %d items, no '%s'",
                 pointer, at[0] ? at : "the top level", cJSON_GetArraySize(cur), tok);
        cJSON_Delete(value);
        return -1;
      }
      cJSON *next = cJSON_GetArrayItem(cur, i);
      if (last) {
        cJSON_ReplaceItemViaPointer(cur, next, value);
        return 0;
      }
      cur = next;
    } else {
      snprintf(why, n, "%s does not resolve in the base scenario: %s is not an object or array",
               pointer, at);
      cJSON_Delete(value);
      return -1;
    }
    size_t used = (size_t)(p - pointer);
    if (used >= sizeof at) used = sizeof at - 1;
    memcpy(at, pointer, used);
    at[used] = '\0';
  }
}

/* ---- seeds ---- */

unsigned long long api_batch_seed(unsigned long long base_seed, int r) {
  /* splitmix64 (Steele, Lea, Flood 2014) of base_seed + (r + 1) * golden gamma */
  unsigned long long z = base_seed + (unsigned long long)(r + 1) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z & SEED_MASK;
}

/* ---- parsing helpers ---- */

/* src cut to n - 1 bytes into dst (snprintf "%s" here trips gcc's -Wrestrict under
 * -fsanitize=address: it cannot tell two members of one struct apart). */
static void copy_name(char *dst, size_t n, const char *src) {
  size_t k = strnlen(src, n - 1);
  memcpy(dst, src, k);
  dst[k] = 0;
}

typedef struct pctx {
  api_errors *e;
  api_batch *b;
} pctx;

/* Rejects members of o not in the NULL-terminated list. */
static void check_keys(pctx *c, const cJSON *o, const char *at, const char *const *allowed) {
  for (const cJSON *it = o->child; it; it = it->next) {
    int ok = 0;
    for (const char *const *a = allowed; *a; a++)
      if (it->string && strcmp(it->string, *a) == 0) ok = 1;
    if (!ok) {
      char ptr[API_POINTER_MAX];
      api_pointer_key(ptr, at, it->string ? it->string : "");
      api_errors_add(c->e, ptr, "unknown member (allowed here: see api/batch.schema.json)");
    }
  }
}

/* A number member: 1 if present and valid, 0 absent (dflt), -1 invalid (error added). */
static int get_num(pctx *c, const cJSON *o, const char *at, const char *key, double lo, double hi,
                   const char *unit, double *out) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!v) return 0;
  char ptr[API_POINTER_MAX];
  api_pointer_key(ptr, at, key);
  if (!cJSON_IsNumber(v) || !isfinite(v->valuedouble)) {
    api_errors_add(c->e, ptr, "must be a finite number (%s)", unit);
    return -1;
  }
  if (v->valuedouble < lo || v->valuedouble > hi) {
    api_errors_add(c->e, ptr, "must be in [%g, %g] %s", lo, hi, unit);
    return -1;
  }
  *out = v->valuedouble;
  return 1;
}

static int get_int(pctx *c, const cJSON *o, const char *at, const char *key, double lo, double hi,
                   double *out) {
  double v = 0;
  int rc = get_num(c, o, at, key, lo, hi, "-", &v);
  if (rc == 1 && v != floor(v)) {
    char ptr[API_POINTER_MAX];
    api_pointer_key(ptr, at, key);
    api_errors_add(c->e, ptr, "must be an integer in [%g, %g]", lo, hi);
    return -1;
  }
  if (rc == 1) *out = v;
  return rc;
}

static int get_str(pctx *c, const cJSON *o, const char *at, const char *key, char *out, size_t n) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (!v) return 0;
  char ptr[API_POINTER_MAX];
  api_pointer_key(ptr, at, key);
  if (!cJSON_IsString(v) || !v->valuestring[0] || strlen(v->valuestring) >= n) {
    api_errors_add(c->e, ptr, "must be a non-empty string of at most %zu bytes", n - 1);
    return -1;
  }
  snprintf(out, n, "%s", v->valuestring);
  return 1;
}

static const cJSON *get_obj(pctx *c, const cJSON *o, const char *key, const char *at) {
  const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
  if (v && !cJSON_IsObject(v)) {
    char ptr[API_POINTER_MAX];
    api_pointer_key(ptr, at, key);
    api_errors_add(c->e, ptr, "must be an object");
    return NULL;
  }
  return v;
}

/* ---- the base scenario ---- */

static int valid_example_name(const char *s) {
  if (!s[0]) return 0;
  for (const char *p = s; *p; p++)
    if (!isalnum((unsigned char)*p) && *p != '-' && *p != '_' && *p != '.') return 0;
  return s[0] != '.';
}

static cJSON *load_base(pctx *c, const cJSON *root, const char *examples_dir) {
  const cJSON *base = get_obj(c, root, "base", "");
  if (!base) {
    if (!cJSON_GetObjectItemCaseSensitive(root, "base"))
      api_errors_add(c->e, "/base", "is required: {\"example\": NAME} or {\"scenario\": {...}}");
    return NULL;
  }
  static const char *const keys[] = {"example", "scenario", NULL};
  check_keys(c, base, "/base", keys);
  const cJSON *ex = cJSON_GetObjectItemCaseSensitive(base, "example");
  const cJSON *sc = cJSON_GetObjectItemCaseSensitive(base, "scenario");
  if (!!ex == !!sc) {
    api_errors_add(c->e, "/base", "needs exactly one of example (a name) and scenario (inline)");
    return NULL;
  }
  if (sc) {
    if (!cJSON_IsObject(sc)) {
      api_errors_add(c->e, "/base/scenario", "must be a scenario object");
      return NULL;
    }
    return cJSON_Duplicate(sc, 1);
  }
  if (!cJSON_IsString(ex) || !valid_example_name(ex->valuestring) || strlen(ex->valuestring) > 80) {
    api_errors_add(c->e, "/base/example", "must be an example name (letters, digits, - _ .)");
    return NULL;
  }
  if (!examples_dir) {
    api_errors_add(c->e, "/base/example", "examples are not available here: give the scenario");
    return NULL;
  }
  char path[4096];
  snprintf(path, sizeof path, "%s/%s.json", examples_dir, ex->valuestring);
  size_t len = 0;
  char *text = api_read_file(path, EXAMPLE_MAX, &len);
  if (!text) {
    api_errors_add(c->e, "/base/example", "no example named '%s' (see /v1/examples)",
                   ex->valuestring);
    return NULL;
  }
  cJSON *doc = cJSON_ParseWithLength(text, len);
  free(text);
  if (!cJSON_IsObject(doc)) {
    cJSON_Delete(doc);
    api_errors_add(c->e, "/base/example", "example '%s' is not a JSON object", ex->valuestring);
    return NULL;
  }
  return doc;
}

/* Validates a scenario document; on failure copies its first error into msg. */
static int scenario_ok(const cJSON *doc, char *msg, size_t n, api_errors *tmp) {
  char *text = cJSON_PrintUnformatted(doc);
  if (!text) {
    snprintf(msg, n, "out of memory");
    return 0;
  }
  api_scenario *sc = NULL;
  tmp->n = 0;
  tmp->truncated = 0;
  int rc = api_scenario_parse(text, strlen(text), &sc, tmp);
  free(text);
  api_scenario_free(sc);
  if (rc == 0) return 1;
  if (tmp->n > 0)
    snprintf(msg, n, "%s: %s%s", tmp->items[0].pointer[0] ? tmp->items[0].pointer : "(root)",
             tmp->items[0].message, tmp->n > 1 ? " (and more)" : "");
  else
    snprintf(msg, n, "invalid scenario");
  return 0;
}

/* ---- sweep axes ---- */

/* v rounded to 15 significant digits: the value JSON text carries exactly. */
static double round15(double v) {
  char t[40];
  snprintf(t, sizeof t, "%.15g", v);
  return strtod(t, NULL);
}

static int parse_axis(pctx *c, const cJSON *ax, int i, double limit) {
  api_batch_axis *a = &c->b->axes[i];
  char at[API_POINTER_MAX];
  api_pointer_index(at, "/sweep/axes", i);
  snprintf(a->def_pointer, sizeof a->def_pointer, "%s", at);
  if (!cJSON_IsObject(ax)) {
    api_errors_add(c->e, at, "must be an object {pointer, values | from, to, step | count}");
    return -1;
  }
  static const char *const keys[] = {"name", "pointer", "values", "from",
                                     "to",   "step",    "count",  NULL};
  int n0 = c->e->n;
  check_keys(c, ax, at, keys);
  char ptr[API_POINTER_MAX];
  if (get_str(c, ax, at, "pointer", a->pointer, sizeof a->pointer) != 1) {
    api_pointer_key(ptr, at, "pointer");
    if (!cJSON_GetObjectItemCaseSensitive(ax, "pointer"))
      api_errors_add(c->e, ptr, "is required: a JSON pointer into the scenario");
    return -1;
  }
  if (a->pointer[0] != '/') {
    api_pointer_key(ptr, at, "pointer");
    api_errors_add(c->e, ptr, "must be a JSON pointer starting with '/', e.g. /seed");
  }
  if (get_str(c, ax, at, "name", a->name, sizeof a->name) == 0)
    copy_name(a->name, sizeof a->name, a->pointer);
  const cJSON *vals = cJSON_GetObjectItemCaseSensitive(ax, "values");
  const cJSON *from = cJSON_GetObjectItemCaseSensitive(ax, "from");
  if (!!vals == !!from) {
    api_errors_add(c->e, at, "needs either values (a list) or a range {from, to, step | count}");
    return -1;
  }
  if (vals) {
    api_pointer_key(ptr, at, "values");
    if (!cJSON_IsArray(vals) || cJSON_GetArraySize(vals) < 1) {
      api_errors_add(c->e, ptr, "must be a non-empty array of values");
      return -1;
    }
    if (cJSON_GetArraySize(vals) > limit) {
      api_errors_add(c->e, ptr, "has %d values, more than the %g runs allowed per batch",
                     cJSON_GetArraySize(vals), limit);
      return -1;
    }
    a->values = cJSON_Duplicate(vals, 1);
    a->n = cJSON_GetArraySize(vals);
    return a->values && c->e->n == n0 ? 0 : -1;
  }
  double f = 0, t = 0, step = 0, count = 0;
  int hf = get_num(c, ax, at, "from", -DBL_MAX, DBL_MAX, "(unit of the pointer)", &f);
  int ht = get_num(c, ax, at, "to", -DBL_MAX, DBL_MAX, "(unit of the pointer)", &t);
  int hs = get_num(c, ax, at, "step", -DBL_MAX, DBL_MAX, "(unit of the pointer)", &step);
  int hc = get_int(c, ax, at, "count", 1, limit, &count);
  if (hf < 0 || ht < 0 || hs < 0 || hc < 0) return -1;
  if (ht == 0) {
    api_errors_add(c->e, at, "a range needs to (with from)");
    return -1;
  }
  if ((hs == 1) == (hc == 1)) {
    api_errors_add(c->e, at, "a range needs exactly one of step and count");
    return -1;
  }
  double n;
  if (hs == 1) {
    api_pointer_key(ptr, at, "step");
    if (step == 0 || (t - f) * step < 0) {
      api_errors_add(c->e, ptr, "must be nonzero and go from %g toward %g", f, t);
      return -1;
    }
    n = floor((t - f) / step * (1 + 1e-12) + 1e-9) + 1;
  } else {
    n = count;
    if (n == 1 && t != f) {
      api_pointer_key(ptr, at, "count");
      api_errors_add(c->e, ptr, "must be >= 2 when from != to");
      return -1;
    }
  }
  if (!(n <= limit)) {
    api_errors_add(c->e, at, "has %.0f values, more than the %g runs allowed per batch", n, limit);
    return -1;
  }
  a->n = (int)n;
  a->values = cJSON_CreateArray();
  if (!a->values) return -1;
  for (int k = 0; k < a->n; k++) {
    double v = hs == 1 ? f + k * step : (a->n == 1 ? f : f + (t - f) * k / (a->n - 1));
    if (hs != 1 && k == a->n - 1) v = t;
    v = round15(v); /* 0.1 * 3 is 0.3 in the scenario and in the table alike */
    cJSON_AddItemToArray(a->values, cJSON_CreateNumber(v));
  }
  return 0;
}

static int parse_sweep(pctx *c, const cJSON *sw, double limit) {
  static const char *const keys[] = {"combine", "axes", NULL};
  check_keys(c, sw, "/sweep", keys);
  char comb[16] = "grid";
  if (get_str(c, sw, "/sweep", "combine", comb, sizeof comb) < 0) return -1;
  if (strcmp(comb, "grid") == 0)
    c->b->zip = 0;
  else if (strcmp(comb, "zip") == 0)
    c->b->zip = 1;
  else {
    api_errors_add(c->e, "/sweep/combine", "must be grid (every combination) or zip (in step)");
    return -1;
  }
  const cJSON *axes = cJSON_GetObjectItemCaseSensitive(sw, "axes");
  if (!cJSON_IsArray(axes) || cJSON_GetArraySize(axes) < 1 ||
      cJSON_GetArraySize(axes) > API_BATCH_MAX_AXES) {
    api_errors_add(c->e, "/sweep/axes", "must be an array of 1 to %d axes", API_BATCH_MAX_AXES);
    return -1;
  }
  int bad = 0, i = 0;
  for (const cJSON *ax = axes->child; ax; ax = ax->next, i++)
    if (parse_axis(c, ax, i, limit)) bad = 1;
  c->b->n_axes = i;
  if (bad) return -1;
  for (int a = 0; a < i; a++)
    for (int b2 = a + 1; b2 < i; b2++)
      if (strcmp(c->b->axes[a].pointer, c->b->axes[b2].pointer) == 0 ||
          strcmp(c->b->axes[a].name, c->b->axes[b2].name) == 0) {
        api_errors_add(c->e, c->b->axes[b2].def_pointer,
                       "repeats the pointer or name of axis %d (%s)", a, c->b->axes[a].pointer);
        return -1;
      }
  /* the product first, in floating point: no overflow, nothing expanded yet */
  double prod = 1;
  for (int a = 0; a < i; a++) {
    if (c->b->zip && c->b->axes[a].n != c->b->axes[0].n) {
      api_errors_add(c->e, c->b->axes[a].def_pointer,
                     "has %d values; zipped axes need equal lengths (axis 0 has %d)",
                     c->b->axes[a].n, c->b->axes[0].n);
      return -1;
    }
    prod = c->b->zip ? c->b->axes[0].n : prod * c->b->axes[a].n;
  }
  if (prod > limit) {
    api_errors_add(c->e, "/sweep/axes", "the grid has %.0f cells, more than the %g runs allowed",
                   prod, limit);
    return -1;
  }
  c->b->n_cells = (int)prod;
  return 0;
}

static int parse_mc(pctx *c, const cJSON *mc, double limit) {
  static const char *const keys[] = {"realisations", "base_seed", NULL};
  check_keys(c, mc, "/monte_carlo", keys);
  double n = 0, s = 0;
  int hn = get_int(c, mc, "/monte_carlo", "realisations", 1, API_BATCH_MAX_LIMIT, &n);
  int hs = get_int(c, mc, "/monte_carlo", "base_seed", 0, 9007199254740991.0, &s);
  if (hn == 0) api_errors_add(c->e, "/monte_carlo/realisations", "is required (1 or more)");
  if (hn != 1 || hs < 0) return -1;
  c->b->realisations = (int)n;
  c->b->base_seed = (unsigned long long)s;
  if ((double)c->b->n_cells * n > limit) {
    api_errors_add(c->e, "/monte_carlo/realisations",
                   "%d cells x %.0f realisations = %.0f runs, more than the %g allowed",
                   c->b->n_cells, n, c->b->n_cells * n, limit);
    return -1;
  }
  return 0;
}

static int parse_constraint(pctx *c, const cJSON *o, int i) {
  char at[API_POINTER_MAX];
  api_pointer_index(at, "/search/constraints", i);
  api_batch_constraint *k = &c->b->constraints[i];
  if (!cJSON_IsObject(o)) {
    api_errors_add(c->e, at, "must be an object {metric, max | min}");
    return -1;
  }
  static const char *const keys[] = {"metric", "max", "min", NULL};
  check_keys(c, o, at, keys);
  if (get_str(c, o, at, "metric", k->metric, sizeof k->metric) != 1) {
    api_errors_add(c->e, at, "needs metric (e.g. control.P_max_W)");
    return -1;
  }
  double lo = 0, hi = 0;
  int hl = get_num(c, o, at, "min", -DBL_MAX, DBL_MAX, "(unit of the metric)", &lo);
  int hh = get_num(c, o, at, "max", -DBL_MAX, DBL_MAX, "(unit of the metric)", &hi);
  if (hl < 0 || hh < 0) return -1;
  if ((hl == 1) == (hh == 1)) {
    api_errors_add(c->e, at, "needs exactly one of max (metric <= max) and min (metric >= min)");
    return -1;
  }
  k->upper = hh == 1;
  k->limit = hh == 1 ? hi : lo;
  return 0;
}

static int parse_param(pctx *c, const cJSON *o, int i) {
  char at[API_POINTER_MAX], ptr[API_POINTER_MAX];
  api_pointer_index(at, "/search/parameters", i);
  api_batch_param *p = &c->b->params[i];
  if (!cJSON_IsObject(o)) {
    api_errors_add(c->e, at, "must be an object {pointer, min, max, initial}");
    return -1;
  }
  static const char *const keys[] = {"name", "pointer", "min", "max", "initial", NULL};
  check_keys(c, o, at, keys);
  if (get_str(c, o, at, "pointer", p->pointer, sizeof p->pointer) != 1) {
    api_errors_add(c->e, at, "needs pointer (a JSON pointer into the scenario)");
    return -1;
  }
  if (get_str(c, o, at, "name", p->name, sizeof p->name) == 0)
    copy_name(p->name, sizeof p->name, p->pointer);
  int hl = get_num(c, o, at, "min", -DBL_MAX, DBL_MAX, "(unit of the pointer)", &p->min);
  int hh = get_num(c, o, at, "max", -DBL_MAX, DBL_MAX, "(unit of the pointer)", &p->max);
  if (hl != 1 || hh != 1) {
    if (hl == 0 || hh == 0) api_errors_add(c->e, at, "needs both bounds min and max");
    return -1;
  }
  if (!(p->max > p->min)) {
    api_pointer_key(ptr, at, "max");
    api_errors_add(c->e, ptr, "must be > min (%g)", p->min);
    return -1;
  }
  p->initial = 0.5 * (p->min + p->max);
  if (get_num(c, o, at, "initial", p->min, p->max, "(within min and max)", &p->initial) < 0)
    return -1;
  return 0;
}

static int parse_search(pctx *c, const cJSON *s, double limit) {
  static const char *const keys[] = {"method",      "objective", "constraints", "parameters",
                                     "budget_runs", "seeds",     "base_seed",   "initial_step",
                                     "tolerance",   NULL};
  check_keys(c, s, "/search", keys);
  api_batch *b = c->b;
  char method[32] = "nelder_mead";
  if (get_str(c, s, "/search", "method", method, sizeof method) < 0) return -1;
  if (strcmp(method, "nelder_mead") != 0) {
    api_errors_add(c->e, "/search/method", "must be nelder_mead (with restarts, docs/model.md)");
    return -1;
  }
  const cJSON *obj = get_obj(c, s, "objective", "/search");
  if (!obj) {
    api_errors_add(c->e, "/search/objective", "is required: {metric, goal}");
    return -1;
  }
  static const char *const okeys[] = {"metric", "goal", NULL};
  check_keys(c, obj, "/search/objective", okeys);
  if (get_str(c, obj, "/search/objective", "metric", b->objective, sizeof b->objective) != 1) {
    api_errors_add(c->e, "/search/objective/metric", "is required, e.g. control.E_max_m");
    return -1;
  }
  char goal[16] = "minimise";
  get_str(c, obj, "/search/objective", "goal", goal, sizeof goal);
  if (strcmp(goal, "minimise") == 0 || strcmp(goal, "minimize") == 0)
    b->maximise = 0;
  else if (strcmp(goal, "maximise") == 0 || strcmp(goal, "maximize") == 0)
    b->maximise = 1;
  else
    api_errors_add(c->e, "/search/objective/goal", "must be minimise or maximise");
  const cJSON *ps = cJSON_GetObjectItemCaseSensitive(s, "parameters");
  if (!cJSON_IsArray(ps) || cJSON_GetArraySize(ps) < 1 ||
      cJSON_GetArraySize(ps) > API_BATCH_MAX_PARAMS) {
    api_errors_add(c->e, "/search/parameters", "must be an array of 1 to %d parameters",
                   API_BATCH_MAX_PARAMS);
    return -1;
  }
  int bad = 0, i = 0;
  for (const cJSON *p = ps->child; p; p = p->next, i++)
    if (parse_param(c, p, i)) bad = 1;
  b->n_params = i;
  const cJSON *cs = cJSON_GetObjectItemCaseSensitive(s, "constraints");
  if (cs) {
    if (!cJSON_IsArray(cs) || cJSON_GetArraySize(cs) > API_BATCH_MAX_CONSTR) {
      api_errors_add(c->e, "/search/constraints", "must be an array of at most %d constraints",
                     API_BATCH_MAX_CONSTR);
      return -1;
    }
    i = 0;
    for (const cJSON *k = cs->child; k; k = k->next, i++)
      if (parse_constraint(c, k, i)) bad = 1;
    b->n_constraints = i;
  }
  double seeds = 1, seed0 = 0, budget = 0;
  b->initial_step = 0.25;
  b->tolerance = 1e-3;
  if (get_int(c, s, "/search", "seeds", 1, 1000, &seeds) < 0) bad = 1;
  if (get_int(c, s, "/search", "base_seed", 0, 9007199254740991.0, &seed0) < 0) bad = 1;
  if (get_num(c, s, "/search", "initial_step", 1e-3, 0.5, "(fraction of each range)",
              &b->initial_step) < 0)
    bad = 1;
  if (get_num(c, s, "/search", "tolerance", 1e-9, 0.5, "(fraction of each range)", &b->tolerance) <
      0)
    bad = 1;
  int hb = get_int(c, s, "/search", "budget_runs", 1, API_BATCH_MAX_LIMIT, &budget);
  if (hb == 0) api_errors_add(c->e, "/search/budget_runs", "is required (runs at most)");
  if (hb != 1 || bad) return -1;
  if (budget > limit) {
    api_errors_add(c->e, "/search/budget_runs", "%.0f runs is more than the %g allowed", budget,
                   limit);
    return -1;
  }
  b->realisations = (int)seeds;
  b->base_seed = (unsigned long long)seed0;
  if (budget < seeds * (b->n_params + 1)) {
    api_errors_add(c->e, "/search/budget_runs",
                   "must be at least seeds x (parameters + 1) = %.0f (one simplex)",
                   seeds * (b->n_params + 1));
    return -1;
  }
  b->budget_runs = (int)budget;
  return 0;
}

static void add_metric(api_batch *b, const char *m) {
  for (int i = 0; i < b->n_metrics; i++)
    if (strcmp(b->metrics[i], m) == 0) return;
  if (b->n_metrics < API_BATCH_MAX_METRICS)
    snprintf(b->metrics[b->n_metrics++], API_BATCH_NAME_MAX, "%s", m);
}

static int parse_metrics(pctx *c, const cJSON *root) {
  api_batch *b = c->b;
  const cJSON *ms = cJSON_GetObjectItemCaseSensitive(root, "metrics");
  if (ms) {
    if (!cJSON_IsArray(ms) || cJSON_GetArraySize(ms) > API_BATCH_MAX_METRICS - 10) {
      api_errors_add(c->e, "/metrics", "must be an array of at most %d metric names",
                     API_BATCH_MAX_METRICS - 10);
      return -1;
    }
    int i = 0;
    for (const cJSON *m = ms->child; m; m = m->next, i++) {
      char ptr[API_POINTER_MAX];
      api_pointer_index(ptr, "/metrics", i);
      if (!cJSON_IsString(m) || !m->valuestring[0] ||
          strlen(m->valuestring) >= API_BATCH_NAME_MAX) {
        api_errors_add(c->e, ptr, "must be a metric name, e.g. channels.receiver.z.std");
        return -1;
      }
      add_metric(b, m->valuestring);
    }
  } else {
    if (cJSON_GetObjectItemCaseSensitive(b->base, "control")) {
      add_metric(b, "control.E_max_m");
      add_metric(b, "control.P_max_W");
    }
    const cJSON *lines = cJSON_GetObjectItemCaseSensitive(b->base, "lines");
    const cJSON *l;
    cJSON_ArrayForEach(l, lines) {
      const cJSON *nm = cJSON_GetObjectItemCaseSensitive(l, "name");
      if (cJSON_IsString(nm) && b->n_metrics < API_BATCH_MAX_METRICS - 10 &&
          strlen(nm->valuestring) < API_BATCH_NAME_MAX - 13) {
        char m[API_BATCH_NAME_MAX];
        snprintf(m, sizeof m, "tension_max.%s", nm->valuestring);
        add_metric(b, m);
      }
    }
  }
  if (b->kind == API_BATCH_SEARCH) {
    add_metric(b, b->objective);
    for (int i = 0; i < b->n_constraints; i++)
      add_metric(b, b->constraints[i].metric);
  }
  return 0;
}

static int apply_overrides(pctx *c, const cJSON *root) {
  const cJSON *ov = get_obj(c, root, "overrides", "");
  if (!ov) return 0;
  for (const cJSON *it = ov->child; it; it = it->next) {
    char ptr[API_POINTER_MAX], why[288];
    api_pointer_key(ptr, "/overrides", it->string ? it->string : "");
    if (api_json_pointer_set(c->b->base, it->string ? it->string : "", cJSON_Duplicate(it, 1), why,
                             sizeof why))
      api_errors_add(c->e, ptr, "%s", why);
  }
  return 0;
}

/* ---- validation of the generated scenarios ---- */

static void value_text(const cJSON *v, char *out, size_t n) {
  char *t = cJSON_PrintUnformatted(v);
  snprintf(out, n, "%s", t ? t : "?");
  if (strlen(out) > 40) snprintf(out + 37, n - 37, "...");
  free(t);
}

static void validate_axes(pctx *c, api_errors *tmp) {
  api_batch *b = c->b;
  char msg[288], why[288], vt[48];
  for (int a = 0; a < b->n_axes; a++) {
    api_batch_axis *ax = &b->axes[a];
    for (int k = 0; k < ax->n; k++) {
      cJSON *doc = cJSON_Duplicate(b->base, 1);
      if (!doc) return;
      const cJSON *v = cJSON_GetArrayItem(ax->values, k);
      char ptr[API_POINTER_MAX];
      if (api_json_pointer_set(doc, ax->pointer, cJSON_Duplicate(v, 1), why, sizeof why)) {
        api_pointer_key(ptr, ax->def_pointer, "pointer");
        api_errors_add(c->e, ptr, "axis '%s': %s", ax->name, why);
        cJSON_Delete(doc);
        break;
      }
      if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
        value_text(v, vt, sizeof vt);
        snprintf(ptr, sizeof ptr, "%s/values/%d", ax->def_pointer, k);
        api_errors_add(c->e, ptr, "axis '%s' (%s = %s): %s", ax->name, ax->pointer, vt, msg);
      }
      cJSON_Delete(doc);
    }
  }
}

static int axis_index(const api_batch *b, int cell, int a) {
  if (b->zip) return cell;
  int idx = cell;
  for (int k = b->n_axes - 1; k > a; k--)
    idx /= b->axes[k].n;
  return idx % b->axes[a].n;
}

static void validate_cells(pctx *c, api_errors *tmp) {
  api_batch *b = c->b;
  if (b->n_axes < 2) return; /* one axis: every cell was checked alone */
  char msg[288];
  int bad = 0;
  for (int cell = 0; cell < b->n_cells && bad < CELL_ERRS_MAX; cell++) {
    api_batch_plan_info plan = {.planned = b->n_runs};
    cJSON *doc = api_batch_scenario(b, &plan, cell * b->realisations, NULL);
    if (!doc) return;
    if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
      char where[160] = "";
      size_t used = 0;
      for (int a = 0; a < b->n_axes && used < sizeof where - 1; a++) {
        char vt[48];
        value_text(cJSON_GetArrayItem(b->axes[a].values, axis_index(b, cell, a)), vt, sizeof vt);
        used += (size_t)snprintf(where + used, sizeof where - used, "%s%s = %s", a ? ", " : "",
                                 b->axes[a].name, vt);
      }
      api_errors_add(c->e, "/sweep", "cell %d (%s): %s", cell, where, msg);
      bad++;
    }
    cJSON_Delete(doc);
  }
}

static void set_params(const api_batch *b, cJSON *doc, const double *x) {
  char why[288];
  for (int p = 0; p < b->n_params; p++)
    api_json_pointer_set(doc, b->params[p].pointer, cJSON_CreateNumber(x[p]), why, sizeof why);
}

static void validate_search(pctx *c, api_errors *tmp) {
  api_batch *b = c->b;
  double x[API_BATCH_MAX_PARAMS];
  char msg[288], why[288], ptr[API_POINTER_MAX];
  for (int p = 0; p < b->n_params; p++) {
    cJSON *doc = cJSON_Duplicate(b->base, 1);
    if (!doc) return;
    if (api_json_pointer_set(doc, b->params[p].pointer, cJSON_CreateNumber(b->params[p].initial),
                             why, sizeof why)) {
      api_pointer_index(ptr, "/search/parameters", p);
      api_pointer_key(ptr, ptr, "pointer");
      api_errors_add(c->e, ptr, "parameter '%s': %s", b->params[p].name, why);
    }
    cJSON_Delete(doc);
  }
  if (c->e->n) return;
  /* the start, each parameter at each bound with the others at the start, both corners */
  for (int t = -2; t < 2 * b->n_params + 1; t++) {
    for (int p = 0; p < b->n_params; p++) {
      x[p] = b->params[p].initial;
      if (t == -2) x[p] = b->params[p].min;
      if (t == -1) x[p] = b->params[p].max;
    }
    int which = t >= 1 ? (t - 1) / 2 : -1;
    if (which >= 0) x[which] = (t - 1) % 2 ? b->params[which].max : b->params[which].min;
    cJSON *doc = cJSON_Duplicate(b->base, 1);
    if (!doc) return;
    set_params(b, doc, x);
    if (!scenario_ok(doc, msg, sizeof msg, tmp)) {
      if (which >= 0) {
        api_pointer_index(ptr, "/search/parameters", which);
        api_errors_add(c->e, ptr, "parameter '%s' (%s = %g): %s", b->params[which].name,
                       b->params[which].pointer, x[which], msg);
      } else {
        api_errors_add(c->e, "/search/parameters", "%s (every parameter at its %s): %s",
                       t == 0 ? "the start" : "a corner",
                       t == -2 ? "min" : (t == -1 ? "max" : "initial"), msg);
      }
    }
    cJSON_Delete(doc);
    if (c->e->n >= CELL_ERRS_MAX) return;
  }
}

int api_batch_parse(const char *text, size_t len, const char *examples_dir, int max_runs,
                    api_batch **out, api_errors *errs) {
  return api_batch_parse_ex(text, len, examples_dir, max_runs, 1, out, errs);
}

int api_batch_parse_ex(const char *text, size_t len, const char *examples_dir, int max_runs,
                       int validate, api_batch **out, api_errors *errs) {
  *out = NULL;
  errs->n = 0;
  errs->truncated = 0;
  if (max_runs < 1) max_runs = API_BATCH_DEFAULT_LIMIT;
  cJSON *root = cJSON_ParseWithLength(text, len);
  if (!cJSON_IsObject(root)) {
    api_errors_add(errs, "", "must be a JSON object (a batch definition: api/batch.schema.json)");
    cJSON_Delete(root);
    return -1;
  }
  api_batch *b = calloc(1, sizeof *b);
  api_errors *tmp = malloc(sizeof *tmp);
  if (!b || !tmp) {
    free(b);
    free(tmp);
    cJSON_Delete(root);
    api_errors_add(errs, "", "out of memory");
    return -1;
  }
  pctx c = {errs, b};
  static const char *const keys[] = {"kind",      "name",     "description", "base",
                                     "overrides", "sweep",    "monte_carlo", "search",
                                     "metrics",   "max_runs", NULL};
  check_keys(&c, root, "", keys);
  const cJSON *kind = cJSON_GetObjectItemCaseSensitive(root, "kind");
  if (kind && !(cJSON_IsString(kind) && strcmp(kind->valuestring, "batch") == 0))
    api_errors_add(errs, "/kind", "must be \"batch\" when given");
  snprintf(b->name, sizeof b->name, "batch");
  get_str(&c, root, "", "name", b->name, sizeof b->name);
  double limit = max_runs, mr = 0;
  if (get_int(&c, root, "", "max_runs", 1, max_runs, &mr) == 1) limit = mr;
  b->base = load_base(&c, root, examples_dir);
  if (b->base) apply_overrides(&c, root);
  const cJSON *sw = get_obj(&c, root, "sweep", "");
  const cJSON *mc = get_obj(&c, root, "monte_carlo", "");
  const cJSON *se = get_obj(&c, root, "search", "");
  b->n_cells = 1;
  b->realisations = 1;
  if (!sw && !mc && !se) {
    if (!errs->n) api_errors_add(errs, "", "needs sweep, monte_carlo or search");
  } else if (se && (sw || mc)) {
    api_errors_add(errs, "/search", "cannot be combined with sweep or monte_carlo");
  } else if (se) {
    b->kind = API_BATCH_SEARCH;
    parse_search(&c, se, limit);
  } else {
    b->kind = mc ? API_BATCH_MONTE_CARLO : API_BATCH_SWEEP;
    b->has_sweep = sw != NULL;
    b->has_mc = mc != NULL;
    if (sw) parse_sweep(&c, sw, limit);
    if (!errs->n && mc) parse_mc(&c, mc, limit);
  }
  if (!errs->n && b->base) parse_metrics(&c, root);
  if (!errs->n && b->base) {
    b->n_runs = b->kind == API_BATCH_SEARCH ? b->budget_runs : b->n_cells * b->realisations;
    char msg[288];
    if (!validate) {
      /* a stored batch, validated when it was submitted */
    } else if (!scenario_ok(b->base, msg, sizeof msg, tmp))
      api_errors_add(errs, "/base", "the base scenario (with the overrides) is invalid: %s", msg);
    else if (b->kind == API_BATCH_SEARCH)
      validate_search(&c, tmp);
    else {
      validate_axes(&c, tmp);
      if (!errs->n) validate_cells(&c, tmp);
    }
  }
  free(tmp);
  cJSON_Delete(root);
  if (errs->n) {
    api_batch_free(b);
    return -1;
  }
  *out = b;
  return 0;
}

void api_batch_free(api_batch *b) {
  if (!b) return;
  for (int a = 0; a < b->n_axes; a++)
    cJSON_Delete(b->axes[a].values);
  cJSON_Delete(b->base);
  free(b);
}

/* ---- metrics ---- */

/* Resolves a dotted path; keys may contain dots: at each level the longest key that is a
 * prefix of the rest (followed by '.' or the end) wins. */
static const cJSON *dotted(const cJSON *o, const char *path) {
  while (*path) {
    if (!cJSON_IsObject(o)) return NULL;
    const cJSON *best = NULL;
    size_t best_len = 0;
    for (const cJSON *it = o->child; it; it = it->next) {
      size_t l = strlen(it->string);
      if (l > best_len && strncmp(path, it->string, l) == 0 &&
          (path[l] == '\0' || path[l] == '.')) {
        best = it;
        best_len = l;
      }
    }
    if (!best) return NULL;
    o = best;
    path += best_len;
    if (*path == '.') path++;
  }
  return o;
}

int api_batch_metric(const cJSON *summary, const char *name, double *v) {
  if (!summary || !name) return -1;
  /* a table row's metrics object has the names themselves as keys */
  const cJSON *x = cJSON_GetObjectItemCaseSensitive(summary, name);
  if (cJSON_IsNumber(x)) {
    *v = x->valuedouble;
    return 0;
  }
  if (strncmp(name, "tension_max.", 12) == 0) {
    const cJSON *ch = cJSON_GetObjectItemCaseSensitive(summary, "channels");
    char key[API_BATCH_NAME_MAX + 16];
    double m = -HUGE_VAL;
    int found = 0;
    for (int e = 0; e < 2; e++) {
      snprintf(key, sizeof key, "%s.tension_%c", name + 12, e ? 'b' : 'a');
      const cJSON *mx =
          cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(ch, key), "max");
      if (cJSON_IsNumber(mx)) {
        found = 1;
        if (mx->valuedouble > m) m = mx->valuedouble;
      }
    }
    if (!found) return -1;
    *v = m;
    return 0;
  }
  x = name[0] == '/' ? api_json_pointer_get(summary, name) : dotted(summary, name);
  if (!cJSON_IsNumber(x)) return -1;
  *v = x->valuedouble;
  return 0;
}

/* ---- planning: the sweep, and the search's Nelder-Mead replay ---- */

typedef struct nm {
  const api_batch *b;
  int n;           /* parameters */
  const double *f; /* penalised objective (minimised) of complete candidates */
  int nk;          /* complete candidates (a prefix) */
  int cap;         /* candidates the budget allows */
  double *u;       /* planned candidates, normalised to [0,1] (cap x n) */
  int nu;
  int stop; /* 1: results are missing or the budget is spent */
} nm;

/* Plans the candidates us[0..m-1] (m >= 1, independent of each other's results). 1 with
 * their values in fs when all are known; 0 when the replay must stop. */
static int eval_many(nm *s, const double *us, int m, double *fs) {
  int known = 1;
  for (int k = 0; k < m; k++) {
    if (s->nu >= s->cap) {
      s->stop = 1;
      return 0;
    }
    memcpy(s->u + (size_t)s->nu * s->n, us + (size_t)k * s->n, sizeof(double) * s->n);
    if (s->nu < s->nk)
      fs[k] = s->f[s->nu];
    else
      known = 0;
    s->nu++;
  }
  if (!known) s->stop = 1;
  return known;
}

static void clamp01(double *u, int n) {
  for (int i = 0; i < n; i++)
    u[i] = u[i] < 0 ? 0 : (u[i] > 1 ? 1 : u[i]);
}

/* One descent from u0 (f0 known, or NAN: evaluated with the simplex). Returns 1 when it
 * ended (simplex below tolerance) with the best in best_u/best_f, 0 when stopped. */
static int nm_descent(nm *s, const double *u0, double f0, double step, double *best_u,
                      double *best_f) {
  int n = s->n;
  double v[(API_BATCH_MAX_PARAMS + 1) * API_BATCH_MAX_PARAMS], fv[API_BATCH_MAX_PARAMS + 1];
  double c[API_BATCH_MAX_PARAMS], xr[API_BATCH_MAX_PARAMS], xe[API_BATCH_MAX_PARAMS];
  double xc[API_BATCH_MAX_PARAMS], fr, fe, fc;
  for (int i = 0; i <= n; i++) {
    memcpy(v + i * n, u0, sizeof(double) * n);
    if (i > 0) {
      double *p = v + i * n + (i - 1);
      *p = *p + step <= 1 ? *p + step : *p - step;
    }
  }
  int first = isnan(f0) ? 0 : 1;
  if (first) fv[0] = f0;
  if (!eval_many(s, v + first * n, n + 1 - first, fv + first)) return 0;
  for (;;) {
    /* sort vertices by value (insertion sort; ties keep the older vertex first) */
    for (int i = 1; i <= n; i++)
      for (int j = i; j > 0 && fv[j] < fv[j - 1]; j--) {
        double t = fv[j];
        fv[j] = fv[j - 1];
        fv[j - 1] = t;
        for (int k = 0; k < n; k++) {
          t = v[j * n + k];
          v[j * n + k] = v[(j - 1) * n + k];
          v[(j - 1) * n + k] = t;
        }
      }
    double size = 0;
    for (int i = 1; i <= n; i++)
      for (int k = 0; k < n; k++)
        size = fmax(size, fabs(v[i * n + k] - v[k]));
    if (size < s->b->tolerance) {
      memcpy(best_u, v, sizeof(double) * n);
      *best_f = fv[0];
      return 1;
    }
    double *w = v + n * n;
    for (int k = 0; k < n; k++) {
      c[k] = 0;
      for (int i = 0; i < n; i++)
        c[k] += v[i * n + k] / n;
    }
    for (int k = 0; k < n; k++)
      xr[k] = c[k] + (c[k] - w[k]);
    clamp01(xr, n);
    if (!eval_many(s, xr, 1, &fr)) return 0;
    if (fr < fv[0]) {
      for (int k = 0; k < n; k++)
        xe[k] = c[k] + 2 * (c[k] - w[k]);
      clamp01(xe, n);
      if (!eval_many(s, xe, 1, &fe)) return 0;
      if (fe < fr) {
        memcpy(w, xe, sizeof(double) * n);
        fv[n] = fe;
      } else {
        memcpy(w, xr, sizeof(double) * n);
        fv[n] = fr;
      }
      continue;
    }
    if (fr < fv[n - 1]) {
      memcpy(w, xr, sizeof(double) * n);
      fv[n] = fr;
      continue;
    }
    int outside = fr < fv[n];
    for (int k = 0; k < n; k++)
      xc[k] = outside ? c[k] + 0.5 * (xr[k] - c[k]) : c[k] + 0.5 * (w[k] - c[k]);
    if (!eval_many(s, xc, 1, &fc)) return 0;
    if (outside ? fc <= fr : fc < fv[n]) {
      memcpy(w, xc, sizeof(double) * n);
      fv[n] = fc;
      continue;
    }
    /* shrink toward the best vertex */
    for (int i = 1; i <= n; i++)
      for (int k = 0; k < n; k++)
        v[i * n + k] = v[k] + 0.5 * (v[i * n + k] - v[k]);
    if (!eval_many(s, v + n, n, fv + 1)) return 0;
  }
}

/* Objective (penalised, to minimise) and feasibility of candidate c from its K runs. */
static void candidate_value(const api_batch *b, const api_batch_result *res, int c, double *fpen,
                            double *fraw, int *feasible) {
  int K = b->realisations;
  double sum = 0;
  *feasible = 1;
  for (int k = 0; k < K; k++) {
    const api_batch_result *r = &res[c * K + k];
    double v;
    if (r->state != API_BATCH_SUCCEEDED || api_batch_metric(r->summary, b->objective, &v)) {
      *fpen = HUGE_VAL;
      *fraw = NAN;
      *feasible = 0;
      return;
    }
    sum += v;
  }
  *fraw = sum / K;
  double f = b->maximise ? -*fraw : *fraw, pen = 0;
  for (int i = 0; i < b->n_constraints; i++) {
    double m = 0, v;
    for (int k = 0; k < K; k++) {
      if (api_batch_metric(res[c * K + k].summary, b->constraints[i].metric, &v)) v = NAN;
      m += v / K;
    }
    double viol =
        b->constraints[i].upper ? m - b->constraints[i].limit : b->constraints[i].limit - m;
    if (isnan(viol)) viol = HUGE_VAL;
    if (viol > 0) {
      *feasible = 0;
      pen += viol / fmax(fabs(b->constraints[i].limit), 1e-12);
    }
  }
  /* an infeasible point is worse than it looks by 1000 (1 + |f|) per unit of relative
   * violation: the simplex is pushed back into the feasible set (docs/model.md) */
  *fpen = pen > 0 ? f + 1e3 * (1 + fabs(f)) * pen : f;
}

static int terminal(api_batch_state s) {
  return s >= API_BATCH_SUCCEEDED;
}

int api_batch_plan(const api_batch *b, const api_batch_result *res, int n_res,
                   api_batch_plan_info *plan) {
  memset(plan, 0, sizeof *plan);
  plan->best = -1;
  plan->best_f = NAN;
  if (b->kind != API_BATCH_SEARCH) {
    plan->planned = b->n_runs;
    plan->finished = 1;
    return 0;
  }
  int K = b->realisations, n = b->n_params;
  int cap = b->budget_runs / K;
  nm s = {.b = b, .n = n, .cap = cap};
  double *fpen = malloc(sizeof(double) * (size_t)(cap + 1));
  plan->x = malloc(sizeof(double) * (size_t)(cap + 1) * (size_t)n);
  plan->f = malloc(sizeof(double) * (size_t)(cap + 1));
  plan->feasible = calloc((size_t)cap + 1, sizeof(int));
  s.u = malloc(sizeof(double) * (size_t)(cap + 1) * (size_t)n);
  if (!fpen || !plan->x || !plan->f || !plan->feasible || !s.u) {
    free(fpen);
    free(s.u);
    api_batch_plan_clear(plan);
    return -1;
  }
  /* the complete candidates: the prefix whose K runs have all ended */
  int nk = 0;
  while (nk < cap && (nk + 1) * K <= n_res) {
    int done = 1;
    for (int k = 0; k < K; k++)
      if (!terminal(res[nk * K + k].state)) done = 0;
    if (!done) break;
    double raw;
    candidate_value(b, res, nk, &fpen[nk], &raw, &plan->feasible[nk]);
    plan->f[nk] = raw;
    if (plan->feasible[nk] && (plan->best < 0 || fpen[nk] < fpen[plan->best])) plan->best = nk;
    nk++;
  }
  s.f = fpen;
  s.nk = nk;
  double u0[API_BATCH_MAX_PARAMS], bu[API_BATCH_MAX_PARAMS], bf = NAN;
  for (int p = 0; p < n; p++)
    u0[p] = (b->params[p].initial - b->params[p].min) / (b->params[p].max - b->params[p].min);
  /* Restarts from the best point: a fresh simplex of the initial size after an improving
   * descent, half the previous size after one that did not improve by 1e-9 (1 + |f|); three
   * in a row without improvement end the search (docs/model.md). */
  double prev = HUGE_VAL, f0 = NAN, step = b->initial_step;
  int stale = 0;
  for (;;) {
    if (!nm_descent(&s, u0, f0, step, bu, &bf)) break;
    if (bf < prev - 1e-9 * (1 + fabs(prev))) {
      stale = 0;
      step = b->initial_step;
      prev = bf;
      memcpy(u0, bu, sizeof u0);
      f0 = bf;
    } else if (++stale >= 3) {
      plan->converged = 1;
      break;
    } else {
      step *= 0.5;
    }
    plan->restarts++;
  }
  plan->n_candidates = s.nu;
  plan->planned = s.nu * K;
  plan->finished = plan->converged || s.nu >= cap;
  for (int c = 0; c < s.nu; c++) {
    for (int p = 0; p < n; p++) {
      const api_batch_param *pp = &b->params[p];
      plan->x[c * n + p] = round15(pp->min + s.u[c * n + p] * (pp->max - pp->min));
    }
    if (c >= nk) {
      plan->f[c] = NAN;
      plan->feasible[c] = 0;
    }
  }
  if (plan->best >= 0) plan->best_f = plan->f[plan->best];
  free(fpen);
  free(s.u);
  return 0;
}

void api_batch_plan_clear(api_batch_plan_info *plan) {
  free(plan->x);
  free(plan->f);
  free(plan->feasible);
  plan->x = NULL;
  plan->f = NULL;
  plan->feasible = NULL;
}

static unsigned long long base_seed_of(const cJSON *doc) {
  const cJSON *s = cJSON_GetObjectItemCaseSensitive(doc, "seed");
  return cJSON_IsNumber(s) && s->valuedouble >= 0 ? (unsigned long long)s->valuedouble : 0;
}

cJSON *api_batch_scenario(const api_batch *b, const api_batch_plan_info *plan, int i,
                          unsigned long long *seed) {
  if (i < 0 || i >= plan->planned) return NULL;
  cJSON *doc = cJSON_Duplicate(b->base, 1);
  if (!doc) return NULL;
  char why[288];
  int K = b->realisations, r = i % K, cell = i / K;
  unsigned long long sd = base_seed_of(doc);
  if (b->kind == API_BATCH_SEARCH) {
    set_params(b, doc, plan->x + (size_t)cell * b->n_params);
  } else {
    for (int a = 0; a < b->n_axes; a++) {
      const cJSON *v = cJSON_GetArrayItem(b->axes[a].values, axis_index(b, cell, a));
      api_json_pointer_set(doc, b->axes[a].pointer, cJSON_Duplicate(v, 1), why, sizeof why);
    }
  }
  if (b->has_mc || b->kind == API_BATCH_SEARCH) {
    sd = api_batch_seed(b->base_seed, r);
    api_json_pointer_set(doc, "/seed", cJSON_CreateNumber((double)sd), why, sizeof why);
  }
  if (seed) *seed = sd;
  return doc;
}

/* ---- table and statistics ---- */

cJSON *api_batch_number(double v) {
  return isfinite(v) ? cJSON_CreateNumber(v) : cJSON_CreateNull();
}

static void add_num(cJSON *o, const char *k, double v) {
  cJSON_AddItemToObject(o, k, api_batch_number(v));
}

/* Turns every finite number under it into raw text that parses back exactly. */
static int exact_numbers(cJSON *it) {
  for (; it; it = it->next) {
    if (cJSON_IsNumber(it) && isfinite(it->valuedouble)) {
      char t[40];
      snprintf(t, sizeof t, "%.15g", it->valuedouble);
      if (strtod(t, NULL) != it->valuedouble) snprintf(t, sizeof t, "%.17g", it->valuedouble);
      char *copy = cJSON_malloc(strlen(t) + 1);
      if (!copy) return -1;
      memcpy(copy, t, strlen(t) + 1);
      it->type = cJSON_Raw;
      it->valuestring = copy;
    } else if (it->child && exact_numbers(it->child)) {
      return -1;
    }
  }
  return 0;
}

char *api_batch_print(const cJSON *j, int formatted) {
  cJSON *d = cJSON_Duplicate(j, 1);
  if (!d || (d->child && exact_numbers(d->child)) || (cJSON_IsNumber(d) && exact_numbers(d))) {
    cJSON_Delete(d);
    return NULL;
  }
  char *t = formatted ? cJSON_Print(d) : cJSON_PrintUnformatted(d);
  cJSON_Delete(d);
  return t;
}

void api_batch_counts(const api_batch_result *res, int n_res, int counts[5]) {
  for (int s = 0; s < 5; s++)
    counts[s] = 0;
  for (int i = 0; i < n_res; i++)
    counts[res[i].state]++;
}

static int n_cols_axes(const api_batch *b) {
  return b->kind == API_BATCH_SEARCH ? b->n_params : b->n_axes;
}

static const char *axis_name(const api_batch *b, int a) {
  return b->kind == API_BATCH_SEARCH ? b->params[a].name : b->axes[a].name;
}

/* Value of column a of run i (a new item). */
static cJSON *axis_value(const api_batch *b, const api_batch_plan_info *plan, int i, int a) {
  int cell = i / b->realisations;
  if (b->kind == API_BATCH_SEARCH)
    return cJSON_CreateNumber(plan->x[(size_t)cell * b->n_params + a]);
  return cJSON_Duplicate(cJSON_GetArrayItem(b->axes[a].values, axis_index(b, cell, a)), 1);
}

static unsigned long long run_seed(const api_batch *b, int i) {
  if (b->has_mc || b->kind == API_BATCH_SEARCH)
    return api_batch_seed(b->base_seed, i % b->realisations);
  return base_seed_of(b->base);
}

cJSON *api_batch_table(const api_batch *b, const api_batch_plan_info *plan,
                       const api_batch_result *res, int n_res) {
  cJSON *t = cJSON_CreateObject();
  if (!t) return NULL;
  cJSON_AddStringToObject(t, "batch", b->name);
  cJSON_AddStringToObject(t, "kind", api_batch_kind_names[b->kind]);
  cJSON *cols = cJSON_AddArrayToObject(t, "columns");
  static const char *const fixed[] = {"run", "run_id", "state", "cell", "realisation"};
  for (int k = 0; k < 5; k++)
    cJSON_AddItemToArray(cols, cJSON_CreateString(fixed[k]));
  for (int a = 0; a < n_cols_axes(b); a++)
    cJSON_AddItemToArray(cols, cJSON_CreateString(axis_name(b, a)));
  cJSON_AddItemToArray(cols, cJSON_CreateString("seed"));
  for (int m = 0; m < b->n_metrics; m++)
    cJSON_AddItemToArray(cols, cJSON_CreateString(b->metrics[m]));
  cJSON_AddItemToArray(cols, cJSON_CreateString("wall_s"));
  cJSON *rows = cJSON_AddArrayToObject(t, "rows");
  int n = n_res < plan->planned ? n_res : plan->planned;
  for (int i = 0; i < n; i++) {
    cJSON *r = cJSON_CreateObject();
    cJSON_AddItemToArray(rows, r);
    cJSON_AddNumberToObject(r, "run", i);
    cJSON_AddStringToObject(r, "run_id", res[i].run_id);
    cJSON_AddStringToObject(r, "state", api_batch_state_names[res[i].state]);
    cJSON_AddNumberToObject(r, "cell", i / b->realisations);
    cJSON_AddNumberToObject(r, "realisation", i % b->realisations);
    cJSON *ax = cJSON_AddObjectToObject(r, "axes");
    for (int a = 0; a < n_cols_axes(b); a++)
      cJSON_AddItemToObject(ax, axis_name(b, a), axis_value(b, plan, i, a));
    cJSON_AddNumberToObject(r, "seed", (double)run_seed(b, i));
    cJSON *ms = cJSON_AddObjectToObject(r, "metrics");
    for (int m = 0; m < b->n_metrics; m++) {
      double v;
      if (res[i].state == API_BATCH_SUCCEEDED &&
          !api_batch_metric(res[i].summary, b->metrics[m], &v))
        add_num(ms, b->metrics[m], v);
      else
        cJSON_AddNullToObject(ms, b->metrics[m]);
    }
    cJSON_AddNumberToObject(r, "wall_s", res[i].wall_s);
  }
  return t;
}

typedef struct sbuf {
  char *p;
  size_t n, cap;
  int oom;
} sbuf;

static void sb_add(sbuf *s, const char *t, size_t len) {
  if (s->oom) return;
  if (s->n + len + 1 > s->cap) {
    size_t cap = s->cap ? s->cap : 4096;
    while (s->n + len + 1 > cap)
      cap *= 2;
    char *p = realloc(s->p, cap);
    if (!p) {
      s->oom = 1;
      return;
    }
    s->p = p;
    s->cap = cap;
  }
  memcpy(s->p + s->n, t, len);
  s->n += len;
  s->p[s->n] = '\0';
}

/* A CSV field (RFC 4180: quoted when it holds a comma, quote or newline). */
static void sb_field(sbuf *s, const char *t, int first) {
  if (!first) sb_add(s, ",", 1);
  if (!strpbrk(t, ",\"\r\n")) {
    sb_add(s, t, strlen(t));
    return;
  }
  sb_add(s, "\"", 1);
  for (const char *c = t; *c; c++) {
    if (*c == '"') sb_add(s, "\"", 1);
    sb_add(s, c, 1);
  }
  sb_add(s, "\"", 1);
}

static void sb_num(sbuf *s, double v) {
  char t[40];
  snprintf(t, sizeof t, "%.17g", v);
  sb_field(s, t, 0);
}

char *api_batch_table_csv(const api_batch *b, const api_batch_plan_info *plan,
                          const api_batch_result *res, int n_res) {
  sbuf s = {0};
  sb_field(&s, "run", 1);
  static const char *const fixed[] = {"run_id", "state", "cell", "realisation"};
  for (int k = 0; k < 4; k++)
    sb_field(&s, fixed[k], 0);
  for (int a = 0; a < n_cols_axes(b); a++)
    sb_field(&s, axis_name(b, a), 0);
  sb_field(&s, "seed", 0);
  for (int m = 0; m < b->n_metrics; m++)
    sb_field(&s, b->metrics[m], 0);
  sb_field(&s, "wall_s", 0);
  sb_add(&s, "\r\n", 2);
  int n = n_res < plan->planned ? n_res : plan->planned;
  for (int i = 0; i < n; i++) {
    char t[40];
    snprintf(t, sizeof t, "%d", i);
    sb_field(&s, t, 1);
    sb_field(&s, res[i].run_id, 0);
    sb_field(&s, api_batch_state_names[res[i].state], 0);
    snprintf(t, sizeof t, "%d", i / b->realisations);
    sb_field(&s, t, 0);
    snprintf(t, sizeof t, "%d", i % b->realisations);
    sb_field(&s, t, 0);
    for (int a = 0; a < n_cols_axes(b); a++) {
      cJSON *v = axis_value(b, plan, i, a);
      if (cJSON_IsNumber(v))
        sb_num(&s, v->valuedouble);
      else if (cJSON_IsString(v))
        sb_field(&s, v->valuestring, 0);
      else {
        char *j = cJSON_PrintUnformatted(v);
        sb_field(&s, j ? j : "", 0);
        free(j);
      }
      cJSON_Delete(v);
    }
    snprintf(t, sizeof t, "%llu", run_seed(b, i));
    sb_field(&s, t, 0);
    for (int m = 0; m < b->n_metrics; m++) {
      double v;
      if (res[i].state == API_BATCH_SUCCEEDED &&
          !api_batch_metric(res[i].summary, b->metrics[m], &v))
        sb_num(&s, v);
      else
        sb_field(&s, "", 0);
    }
    sb_num(&s, res[i].wall_s);
    sb_add(&s, "\r\n", 2);
  }
  if (s.oom) {
    free(s.p);
    return NULL;
  }
  return s.p;
}

double api_batch_percentile(const double *v, int n, double p) {
  if (n <= 0) return NAN;
  double h = (n - 1) * p / 100.0;
  int lo = (int)floor(h);
  if (lo >= n - 1) return v[n - 1];
  return v[lo] + (h - lo) * (v[lo + 1] - v[lo]);
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

/* Statistics of v[0..n-1] (sorted in place) into a new object. */
static cJSON *stats_of(double *v, int n, int cdf) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddNumberToObject(o, "n", n);
  if (n == 0) return o;
  qsort(v, (size_t)n, sizeof *v, cmp_double);
  double mean = 0, var = 0;
  for (int i = 0; i < n; i++)
    mean += v[i] / n;
  for (int i = 0; i < n; i++)
    var += (v[i] - mean) * (v[i] - mean);
  add_num(o, "mean", mean);
  add_num(o, "std", n > 1 ? sqrt(var / (n - 1)) : 0.0);
  add_num(o, "min", v[0]);
  add_num(o, "max", v[n - 1]);
  static const double ps[] = {5, 50, 95, 99};
  static const char *const pn[] = {"p5", "p50", "p95", "p99"};
  for (int k = 0; k < 4; k++)
    add_num(o, pn[k], api_batch_percentile(v, n, ps[k]));
  if (cdf) {
    cJSON *c = cJSON_AddObjectToObject(o, "cdf");
    cJSON *x = cJSON_AddArrayToObject(c, "x"), *p = cJSON_AddArrayToObject(c, "p");
    for (int i = 0; i < n; i++) {
      cJSON_AddItemToArray(x, api_batch_number(v[i]));
      cJSON_AddItemToArray(p, cJSON_CreateNumber((double)(i + 1) / n));
    }
  }
  return o;
}

/* Metric m of runs first..first+count-1 that succeeded, into v; returns how many. */
static int collect(const api_batch *b, const api_batch_result *res, int n_res, int first, int count,
                   int m, double *v) {
  int k = 0;
  for (int i = first; i < first + count && i < n_res; i++) {
    double x;
    if (res[i].state == API_BATCH_SUCCEEDED && !api_batch_metric(res[i].summary, b->metrics[m], &x))
      v[k++] = x;
  }
  return k;
}

static cJSON *search_stats(const api_batch *b, const api_batch_plan_info *plan,
                           const api_batch_result *res, int n_res) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "method", "nelder_mead");
  cJSON_AddStringToObject(o, "objective", b->objective);
  cJSON_AddStringToObject(o, "goal", b->maximise ? "maximise" : "minimise");
  cJSON_AddBoolToObject(o, "finished", plan->finished);
  cJSON_AddBoolToObject(o, "converged", plan->converged);
  cJSON_AddNumberToObject(o, "restarts", plan->restarts);
  cJSON_AddNumberToObject(o, "candidates", plan->n_candidates);
  cJSON_AddNumberToObject(o, "seeds", b->realisations);
  int K = b->realisations;
  double *v = malloc(sizeof(double) * (size_t)K);
  cJSON *hist = cJSON_CreateArray();
  for (int c = 0; c < plan->n_candidates; c++) {
    cJSON *h = cJSON_CreateObject();
    cJSON_AddNumberToObject(h, "candidate", c);
    cJSON *x = cJSON_AddObjectToObject(h, "x");
    for (int p = 0; p < b->n_params; p++)
      add_num(x, b->params[p].name, plan->x[c * b->n_params + p]);
    if (isnan(plan->f[c]))
      cJSON_AddNullToObject(h, "objective");
    else
      add_num(h, "objective", plan->f[c]);
    cJSON_AddBoolToObject(h, "feasible", plan->feasible[c]);
    cJSON *runs = cJSON_AddArrayToObject(h, "runs");
    for (int k = 0; k < K; k++)
      cJSON_AddItemToArray(runs, cJSON_CreateNumber(c * K + k));
    cJSON_AddItemToArray(hist, h);
  }
  if (plan->best >= 0 && v) {
    int c = plan->best;
    cJSON *best = cJSON_AddObjectToObject(o, "best");
    cJSON_AddNumberToObject(best, "candidate", c);
    cJSON *x = cJSON_AddObjectToObject(best, "x");
    for (int p = 0; p < b->n_params; p++)
      add_num(x, b->params[p].name, plan->x[c * b->n_params + p]);
    add_num(best, "objective", plan->f[c]);
    cJSON *ms = cJSON_AddObjectToObject(best, "metrics");
    for (int m = 0; m < b->n_metrics; m++) {
      int k = collect(b, res, n_res, c * K, K, m, v);
      cJSON_AddItemToObject(ms, b->metrics[m], stats_of(v, k, 0));
    }
  } else {
    cJSON_AddNullToObject(o, "best");
  }
  cJSON_AddItemToObject(o, "history", hist);
  free(v);
  return o;
}

cJSON *api_batch_stats(const api_batch *b, const api_batch_plan_info *plan,
                       const api_batch_result *res, int n_res) {
  cJSON *o = cJSON_CreateObject();
  if (!o) return NULL;
  cJSON_AddStringToObject(o, "batch", b->name);
  cJSON_AddStringToObject(o, "kind", api_batch_kind_names[b->kind]);
  int counts[5];
  api_batch_counts(res, n_res, counts);
  cJSON_AddNumberToObject(o, "runs_succeeded", counts[API_BATCH_SUCCEEDED]);
  if (b->kind == API_BATCH_SEARCH) {
    cJSON_AddItemToObject(o, "search", search_stats(b, plan, res, n_res));
    return o;
  }
  int R = b->realisations;
  int cap = R > n_res ? R : n_res;
  double *v = malloc(sizeof(double) * (size_t)(cap > 0 ? cap : 1));
  if (!v) return o;
  /* every run together (for a sweep: the spread over the grid) */
  cJSON *all = cJSON_AddObjectToObject(o, "all");
  for (int m = 0; m < b->n_metrics; m++) {
    int k = collect(b, res, n_res, 0, n_res, m, v);
    cJSON_AddItemToObject(all, b->metrics[m], stats_of(v, k, b->has_mc && !b->has_sweep));
  }
  if (b->has_mc) {
    cJSON *cells = cJSON_AddArrayToObject(o, "cells");
    for (int c = 0; c < b->n_cells; c++) {
      cJSON *co = cJSON_CreateObject();
      cJSON_AddItemToArray(cells, co);
      cJSON_AddNumberToObject(co, "cell", c);
      cJSON *ax = cJSON_AddObjectToObject(co, "axes");
      for (int a = 0; a < b->n_axes; a++)
        cJSON_AddItemToObject(ax, b->axes[a].name, axis_value(b, plan, c * R, a));
      cJSON *ms = cJSON_AddObjectToObject(co, "metrics");
      for (int m = 0; m < b->n_metrics; m++) {
        int k = collect(b, res, n_res, c * R, R, m, v);
        cJSON_AddItemToObject(ms, b->metrics[m], stats_of(v, k, 1));
      }
    }
  }
  free(v);
  return o;
}

void api_batch_cell_values(const api_batch *b, const api_batch_result *res, int n_res,
                           const char *metric, double *out, double *lo, double *hi) {
  int R = b->realisations;
  double *v = malloc(sizeof(double) * (size_t)R);
  for (int c = 0; c < b->n_cells; c++) {
    int k = 0;
    for (int r = 0; v && r < R && c * R + r < n_res; r++) {
      double x;
      const api_batch_result *rr = &res[c * R + r];
      if (rr->state == API_BATCH_SUCCEEDED && !api_batch_metric(rr->summary, metric, &x))
        v[k++] = x;
    }
    double mean = 0;
    for (int i = 0; i < k; i++)
      mean += v[i] / k;
    out[c] = k ? mean : NAN;
    if (lo || hi) {
      if (k) qsort(v, (size_t)k, sizeof *v, cmp_double);
      if (lo) lo[c] = k ? api_batch_percentile(v, k, 5) : NAN;
      if (hi) hi[c] = k ? api_batch_percentile(v, k, 95) : NAN;
    }
  }
  free(v);
}
