/* api/batch.c - a batch definition (api/batch.h, api/batch.schema.json) on the field engine
 * (api/fields.h): the tables of its objects, the base scenario and the overrides, the sweep
 * axes, Monte Carlo, the search, the metric list, and the seeds. The scenarios the batch
 * generates are made and checked by api/batch_expand.c. */
#include <ctype.h>
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/batch_in.h"
#include "api/file.h"

const char *const api_batch_kind_names[3] = {"sweep", "monte_carlo", "search"};
const char *const api_batch_state_names[5] = {"pending", "running", "succeeded", "failed",
                                              "cancelled"};

#define SEED_MASK   ((1ULL << 49) - 1ULL) /* < 1e15: prints exactly in 15 digits */
#define EXAMPLE_MAX ((size_t)64 << 20)

/* ---- seeds ---- */

unsigned long long api_batch_seed(unsigned long long base_seed, int r) {
  /* splitmix64 (Steele, Lea, Flood 2014) of base_seed + (r + 1) * golden gamma */
  unsigned long long z = base_seed + (unsigned long long)(r + 1) * 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  z ^= z >> 31;
  return z & SEED_MASK;
}

double api_batch_round15(double v) {
  char t[40];
  snprintf(t, sizeof t, "%.15g", v);
  return strtod(t, NULL);
}

/* ---- the tables (api/batch.schema.json) ---- */

static const char *const kind_names[] = {"batch"};
static const char *const combine_names[] = {"grid", "zip"}; /* the index is api_batch.zip */

enum {
  R_KIND,
  R_NAME,
  R_DESCRIPTION,
  R_BASE,
  R_OVERRIDES,
  R_SWEEP,
  R_MC,
  R_SEARCH,
  R_METRICS,
  R_MAX_RUNS
};
static const api_row root_rows[] = {
    BATCH_CHECK_ENUM("kind", kind_names),
    BATCH_STR("name", api_batch, name, API_HAS_DEF),
    API_SUB("description", 0), /* free text, not checked */
    BATCH_SUB_REQ("base", "{\"example\": NAME} or {\"scenario\": {...}}"),
    API_SUB("overrides", 0),
    API_SUB("sweep", 0),
    API_SUB("monte_carlo", 0),
    API_SUB("search", 0),
    API_SUB("metrics", 0),
    API_SUB("max_runs", 0), /* max_runs_row, up to the caller's limit */
};
static const api_table root_table = BATCH_TABLE(root_rows);
/* the runs the definition allows itself: 1 .. the service's (or CLI's) limit, into an int */
static const api_row max_runs_row = {
    .key = "max_runs", .type = API_T_INT, .lo = 1, .hi = API_BATCH_RUNS_MAX, .unit = "-", .off = 0};

enum { B_EXAMPLE, B_SCENARIO };
static const api_row base_rows[] = {API_SUB("example", 0), API_SUB("scenario", 0)};
static const api_table base_table = BATCH_TABLE(base_rows);

enum { SW_COMBINE, SW_AXES };
static const api_row sweep_rows[] = {
    API_ENUM("combine", api_batch, zip, API_HAS_DEF, combine_names, 2, "grid"),
    BATCH_SUB_REQ("axes", "1 to 8 axes {pointer, values | from, to, step | count}"),
};
static const api_table sweep_table = BATCH_TABLE(sweep_rows);

/* one axis, before it is expanded */
typedef struct axis_in {
  char name[API_BATCH_NAME_MAX];
  char pointer[API_POINTER_MAX];
  double from, to, step;
} axis_in;
enum { A_NAME, A_POINTER, A_VALUES, A_FROM, A_TO, A_STEP, A_COUNT };
static const api_row axis_rows[] = {
    BATCH_STR("name", axis_in, name, 0),
    {.key = "pointer",
     .type = API_T_STR,
     .flags = API_REQ | API_NONEMPTY,
     .unit = "",
     .off = offsetof(axis_in, pointer),
     .size = API_POINTER_MAX,
     .hint = "a JSON pointer into the scenario"},
    API_SUB("values", 0),
    API_NUM("from", axis_in, from, 0, -INFINITY, INFINITY, 0, "unit of the pointer"),
    API_NUM("to", axis_in, to, 0, -INFINITY, INFINITY, 0, "unit of the pointer"),
    API_NUM("step", axis_in, step, 0, -INFINITY, INFINITY, 0, "unit of the pointer"),
    API_SUB("count", 0), /* count_row, up to the runs allowed */
};
static const api_table axis_table = BATCH_TABLE(axis_rows);
static const api_row count_row = {
    .key = "count", .type = API_T_INT, .lo = 1, .hi = API_BATCH_RUNS_MAX, .unit = "-", .off = 0};

enum { MC_REALISATIONS, MC_BASE_SEED };
static const api_row mc_rows[] = {
    {.key = "realisations",
     .type = API_T_INT,
     .flags = API_REQ,
     .lo = 1,
     .hi = API_BATCH_RUNS_MAX,
     .unit = "-",
     .off = offsetof(api_batch, realisations),
     .hint = "1 or more (runs per sweep cell, or in all)"},
    API_INTR("base_seed", API_T_U64, api_batch, base_seed, API_HAS_DEF, 0, API_BATCH_SEED_MAX, 0),
};
static const api_table mc_table = BATCH_TABLE(mc_rows);

/* ---- parsing helpers ---- */

void api_batch_copy_name(char *dst, size_t n, const char *src) {
  size_t k = strnlen(src, n - 1);
  memcpy(dst, src, k);
  dst[k] = 0;
}

int api_batch_has(const api_errors *e, int n0, const char *at, const cJSON *it, const char *key) {
  if (!it) return 0;
  char p[API_POINTER_MAX];
  api_pointer_key(p, at, key);
  for (int i = n0; i < e->n; i++)
    if (strcmp(e->items[i].pointer, p) == 0) return -1;
  return 1;
}

/* it when it is an object; NULL when absent, or not an object (an error at ptr) */
static const cJSON *object_or_null(api_errors *e, const cJSON *it, const char *ptr) {
  if (it && !cJSON_IsObject(it)) {
    api_errors_add(e, ptr, "must be an object, not %s", api_type_name(it));
    return NULL;
  }
  return it;
}

/* ---- the base scenario ---- */

static int valid_example_name(const char *s) {
  if (!s[0]) return 0;
  for (const char *p = s; *p; p++)
    if (!isalnum((unsigned char)*p) && *p != '-' && *p != '_' && *p != '.') return 0;
  return s[0] != '.';
}

static cJSON *load_base(api_batch_pctx *c, const cJSON *base, const char *examples_dir) {
  if (!base) return NULL; /* the walk said it is required */
  const cJSON *f[2];
  char none;
  if (api_fields_object(c->e, base, "/base", &base_table, &none, f)) return NULL;
  const cJSON *ex = f[B_EXAMPLE], *sc = f[B_SCENARIO];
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

static void apply_overrides(api_batch_pctx *c, const cJSON *ov) {
  ov = object_or_null(c->e, ov, "/overrides");
  if (!ov) return;
  for (const cJSON *it = ov->child; it; it = it->next) {
    char ptr[API_POINTER_MAX], why[288];
    api_pointer_key(ptr, "/overrides", it->string ? it->string : "");
    if (api_json_pointer_set(c->b->base, it->string ? it->string : "", cJSON_Duplicate(it, 1), why,
                             sizeof why))
      api_errors_add(c->e, ptr, "%s", why);
  }
}

/* ---- sweep axes ---- */

static void parse_axis(void *user, const cJSON *ax, const char *at, int i) {
  api_batch_pctx *c = user;
  api_errors *e = c->e;
  api_batch_axis *a = &c->b->axes[i];
  api_batch_copy_name(a->def_pointer, sizeof a->def_pointer, at);
  if (!cJSON_IsObject(ax)) {
    api_errors_add(e, at, "must be an object {pointer, values | from, to, step | count}, not %s",
                   api_type_name(ax));
    c->bad = 1;
    return;
  }
  const int n0 = e->n;
  const cJSON *f[API_FOUND_MAX];
  axis_in in;
  memset(&in, 0, sizeof in);
  api_fields_object(e, ax, at, &axis_table, &in, f);
  char ptr[API_POINTER_MAX];
  if (api_batch_has(e, n0, at, f[A_POINTER], "pointer") != 1) {
    c->bad = 1;
    return;
  }
  api_batch_copy_name(a->pointer, sizeof a->pointer, in.pointer);
  if (a->pointer[0] != '/') {
    api_pointer_key(ptr, at, "pointer");
    api_errors_add(e, ptr, "must be a JSON pointer starting with '/', e.g. /seed");
  }
  api_batch_copy_name(a->name, sizeof a->name, f[A_NAME] ? in.name : a->pointer);
  const cJSON *vals = f[A_VALUES], *from = f[A_FROM];
  if (!!vals == !!from) {
    api_errors_add(e, at, "needs either values (a list) or a range {from, to, step | count}");
    c->bad = 1;
    return;
  }
  const double limit = c->limit;
  if (vals) {
    api_pointer_key(ptr, at, "values");
    if (cJSON_IsArray(vals) && cJSON_GetArraySize(vals) > limit) {
      api_errors_add(e, ptr, "has %d values, more than the %g runs allowed per batch",
                     cJSON_GetArraySize(vals), limit);
      c->bad = 1;
      return;
    }
    if (api_fields_array(e, vals, ptr, 1, (int)limit, "values", NULL, NULL) < 0) {
      c->bad = 1;
      return;
    }
    a->values = cJSON_Duplicate(vals, 1);
    a->n = cJSON_GetArraySize(vals);
    if (!a->values || e->n != n0) c->bad = 1;
    return;
  }
  const double f0 = in.from, t = in.to, step = in.step;
  int count = 0, hc = 0;
  if (f[A_COUNT]) {
    api_pointer_key(ptr, at, "count");
    hc = api_fields_value_in(e, &count_row, 1, limit, f[A_COUNT], ptr, &count) ? 1 : -1;
  }
  int hf = api_batch_has(e, n0, at, from, "from"), ht = api_batch_has(e, n0, at, f[A_TO], "to");
  int hs = api_batch_has(e, n0, at, f[A_STEP], "step");
  if (hf < 0 || ht < 0 || hs < 0 || hc < 0) {
    c->bad = 1;
    return;
  }
  if (ht == 0) {
    api_errors_add(e, at, "a range needs to (with from)");
    c->bad = 1;
    return;
  }
  if ((hs == 1) == (hc == 1)) {
    api_errors_add(e, at, "a range needs exactly one of step and count");
    c->bad = 1;
    return;
  }
  double n;
  if (hs == 1) {
    api_pointer_key(ptr, at, "step");
    if (step == 0 || (t - f0) * step < 0) {
      api_errors_add(e, ptr, "must be nonzero and go from %g toward %g", f0, t);
      c->bad = 1;
      return;
    }
    n = floor((t - f0) / step * (1 + 1e-12) + 1e-9) + 1;
  } else {
    n = count;
    if (n == 1 && t != f0) {
      api_pointer_key(ptr, at, "count");
      api_errors_add(e, ptr, "must be >= 2 when from != to");
      c->bad = 1;
      return;
    }
  }
  if (!(n <= limit)) {
    api_errors_add(e, at, "has %.0f values, more than the %g runs allowed per batch", n, limit);
    c->bad = 1;
    return;
  }
  a->n = (int)n;
  a->values = cJSON_CreateArray();
  if (!a->values) {
    c->bad = 1;
    return;
  }
  for (int k = 0; k < a->n; k++) {
    double v = hs == 1 ? f0 + k * step : (a->n == 1 ? f0 : f0 + (t - f0) * k / (a->n - 1));
    if (hs != 1 && k == a->n - 1) v = t;
    v = api_batch_round15(v); /* 0.1 * 3 is 0.3 in the scenario and in the table alike */
    cJSON_AddItemToArray(a->values, cJSON_CreateNumber(v));
  }
}

static int parse_sweep(api_batch_pctx *c, const cJSON *sw) {
  api_batch *b = c->b;
  const cJSON *f[API_FOUND_MAX];
  api_fields_object(c->e, sw, "/sweep", &sweep_table, b, f);
  if (!f[SW_AXES]) return -1;
  const int n =
      api_fields_array(c->e, f[SW_AXES], "/sweep/axes", 1, API_BATCH_MAX_AXES, "axes", NULL, NULL);
  if (n < 0) return -1;
  c->bad = 0;
  api_fields_each(f[SW_AXES], "/sweep/axes", n, parse_axis, c);
  b->n_axes = n;
  if (c->bad) return -1;
  for (int a = 0; a < n; a++)
    for (int b2 = a + 1; b2 < n; b2++)
      if (strcmp(b->axes[a].pointer, b->axes[b2].pointer) == 0 ||
          strcmp(b->axes[a].name, b->axes[b2].name) == 0) {
        api_errors_add(c->e, b->axes[b2].def_pointer, "repeats the pointer or name of axis %d (%s)",
                       a, b->axes[a].pointer);
        return -1;
      }
  /* the product first, in floating point: no overflow, nothing expanded yet */
  double prod = 1;
  for (int a = 0; a < n; a++) {
    if (b->zip && b->axes[a].n != b->axes[0].n) {
      api_errors_add(c->e, b->axes[a].def_pointer,
                     "has %d values; zipped axes need equal lengths (axis 0 has %d)", b->axes[a].n,
                     b->axes[0].n);
      return -1;
    }
    prod = b->zip ? b->axes[0].n : prod * b->axes[a].n;
  }
  if (prod > c->limit) {
    api_errors_add(c->e, "/sweep/axes", "the grid has %.0f cells, more than the %g runs allowed",
                   prod, c->limit);
    return -1;
  }
  b->n_cells = (int)prod;
  return 0;
}

/* ---- Monte Carlo ---- */

static int parse_mc(api_batch_pctx *c, const cJSON *mc) {
  api_batch *b = c->b;
  const int n0 = c->e->n;
  const cJSON *f[API_FOUND_MAX];
  api_fields_object(c->e, mc, "/monte_carlo", &mc_table, b, f);
  if (api_batch_has(c->e, n0, "/monte_carlo", f[MC_REALISATIONS], "realisations") != 1 ||
      api_batch_has(c->e, n0, "/monte_carlo", f[MC_BASE_SEED], "base_seed") < 0)
    return -1;
  const double n = b->realisations;
  if ((double)b->n_cells * n > c->limit) {
    api_errors_add(c->e, "/monte_carlo/realisations",
                   "%d cells x %.0f realisations = %.0f runs, more than the %g allowed", b->n_cells,
                   n, b->n_cells * n, c->limit);
    return -1;
  }
  return 0;
}

/* ---- the metrics of the table ---- */

static void add_metric(api_batch *b, const char *m) {
  for (int i = 0; i < b->n_metrics; i++)
    if (strcmp(b->metrics[i], m) == 0) return;
  if (b->n_metrics < API_BATCH_MAX_METRICS)
    snprintf(b->metrics[b->n_metrics++], API_BATCH_NAME_MAX, "%s", m);
}

static void metric_item(void *user, const cJSON *m, const char *ptr, int i) {
  (void)i;
  api_batch_pctx *c = user;
  if (!cJSON_IsString(m) || !m->valuestring[0] || strlen(m->valuestring) >= API_BATCH_NAME_MAX)
    api_errors_add(c->e, ptr,
                   "must be a metric name (a non-empty string of at most %d characters), e.g. "
                   "channels.receiver.z.std",
                   API_BATCH_NAME_MAX - 1);
  else
    add_metric(c->b, m->valuestring);
}

static void parse_metrics(api_batch_pctx *c, const cJSON *ms) {
  api_batch *b = c->b;
  if (ms) {
    if (api_fields_array(c->e, ms, "/metrics", 0, API_BATCH_MAX_METRICS - 10, "metric names",
                         metric_item, c) < 0)
      return;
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
}

/* ---- the definition ---- */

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
  cJSON *root = api_fields_parse_json(text, len, errs); /* strict: no trailing data, UTF-8 */
  if (!root) return -1;
  if (!cJSON_IsObject(root)) {
    api_errors_add(errs, "", "must be a JSON object (a batch definition: api/batch.schema.json)");
    cJSON_Delete(root);
    return -1;
  }
  api_batch *b = calloc(1, sizeof *b);
  if (!b) {
    cJSON_Delete(root);
    api_errors_add(errs, "", "out of memory");
    return -1;
  }
  snprintf(b->name, sizeof b->name, "batch");
  api_batch_pctx c = {errs, b, max_runs, 0};
  const cJSON *f[API_FOUND_MAX];
  api_fields_object(errs, root, "", &root_table, b, f);
  int mr = 0;
  if (f[R_MAX_RUNS] &&
      api_fields_value_in(errs, &max_runs_row, 1, max_runs, f[R_MAX_RUNS], "/max_runs", &mr))
    c.limit = mr;
  b->base = load_base(&c, f[R_BASE], examples_dir);
  if (b->base) apply_overrides(&c, f[R_OVERRIDES]);
  const cJSON *sw = object_or_null(errs, f[R_SWEEP], "/sweep");
  const cJSON *mc = object_or_null(errs, f[R_MC], "/monte_carlo");
  const cJSON *se = object_or_null(errs, f[R_SEARCH], "/search");
  b->n_cells = 1;
  b->realisations = 1;
  if (!sw && !mc && !se) {
    if (!errs->n) api_errors_add(errs, "", "needs sweep, monte_carlo or search");
  } else if (se && (sw || mc)) {
    api_errors_add(errs, "/search", "cannot be combined with sweep or monte_carlo");
  } else if (se) {
    b->kind = API_BATCH_SEARCH;
    api_batch_parse_search(&c, se);
  } else {
    b->kind = mc ? API_BATCH_MONTE_CARLO : API_BATCH_SWEEP;
    b->has_sweep = sw != NULL;
    b->has_mc = mc != NULL;
    if (sw) parse_sweep(&c, sw);
    if (!errs->n && mc) parse_mc(&c, mc);
  }
  if (!errs->n && b->base) parse_metrics(&c, f[R_METRICS]);
  if (!errs->n && b->base) {
    b->n_runs = b->kind == API_BATCH_SEARCH ? b->budget_runs : b->n_cells * b->realisations;
    if (validate) api_batch_check_scenarios(b, errs); /* else a stored batch, checked before */
  }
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
