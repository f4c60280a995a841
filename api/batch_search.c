/* api/batch_search.c - a search: its definition (objective, parameters, constraints, budget
 * on the field engine), the metrics of a run summary, and the planner (api/batch.h): every
 * run of a sweep or Monte Carlo, and the replay of a search's Nelder-Mead from the results
 * so far. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/batch_in.h"

/* ---- the definition of a search (api/batch.schema.json's "search") ---- */

static const char *const method_names[] = {"nelder_mead"};
/* the index & 1 is api_batch.maximise */
static const char *const goal_names[] = {"minimise", "maximise", "minimize", "maximize"};

static const api_row objective_rows[] = {
    {.key = "metric",
     .type = API_T_STR,
     .flags = API_REQ | API_NONEMPTY,
     .unit = "",
     .off = offsetof(api_batch, objective),
     .size = API_BATCH_NAME_MAX,
     .hint = "a number of the run summary, e.g. control.E_max_m"},
    API_ENUM("goal", api_batch, maximise, API_HAS_DEF, goal_names, 4, "minimise"),
};
static const api_table objective_table = BATCH_TABLE(objective_rows);

enum {
  S_METHOD,
  S_OBJECTIVE,
  S_CONSTRAINTS,
  S_PARAMETERS,
  S_BUDGET,
  S_SEEDS,
  S_BASE_SEED,
  S_STEP,
  S_TOLERANCE
};
static const api_row search_rows[] = {
    BATCH_CHECK_ENUM("method", method_names),
    {.key = "objective",
     .type = API_T_OBJECT,
     .flags = API_REQ,
     .unit = "",
     .off = 0,
     .child = &objective_table,
     .hint = "{metric, goal}"},
    API_SUB("constraints", 0),
    BATCH_SUB_REQ("parameters", "1 to 8 parameters {pointer, min, max, initial}"),
    {.key = "budget_runs",
     .type = API_T_INT,
     .flags = API_REQ,
     .lo = 1,
     .hi = API_BATCH_RUNS_MAX,
     .unit = "-",
     .off = offsetof(api_batch, budget_runs),
     .hint = "the runs at most"},
    API_INTR("seeds", API_T_INT, api_batch, realisations, API_HAS_DEF, 1, 1000, 1),
    API_INTR("base_seed", API_T_U64, api_batch, base_seed, API_HAS_DEF, 0, API_BATCH_SEED_MAX, 0),
    API_NUM("initial_step", api_batch, initial_step, API_HAS_DEF, 1e-3, 0.5, 0.25,
            "fraction of each range"),
    API_NUM("tolerance", api_batch, tolerance, API_HAS_DEF, 1e-9, 0.5, 1e-3,
            "fraction of each range"),
};
static const api_table search_table = BATCH_TABLE(search_rows);

enum { P_NAME, P_POINTER, P_MIN, P_MAX, P_INITIAL };
static const api_row param_rows[] = {
    BATCH_STR("name", api_batch_param, name, 0),
    {.key = "pointer",
     .type = API_T_STR,
     .flags = API_REQ | API_NONEMPTY,
     .unit = "",
     .off = offsetof(api_batch_param, pointer),
     .size = API_POINTER_MAX,
     .hint = "a JSON pointer into the scenario"},
    {.key = "min",
     .type = API_T_NUM,
     .flags = API_REQ,
     .lo = -INFINITY,
     .hi = INFINITY,
     .unit = "unit of the pointer",
     .off = offsetof(api_batch_param, min),
     .hint = "the lower bound (unit of the pointer)"},
    {.key = "max",
     .type = API_T_NUM,
     .flags = API_REQ,
     .lo = -INFINITY,
     .hi = INFINITY,
     .unit = "unit of the pointer",
     .off = offsetof(api_batch_param, max),
     .hint = "the upper bound (unit of the pointer)"},
    API_SUB("initial", 0), /* initial_row, between min and max */
};
static const api_table param_table = BATCH_TABLE(param_rows);
static const api_row initial_row = {
    .key = "initial", .type = API_T_NUM, .unit = "unit of the pointer", .off = 0};

typedef struct constraint_in {
  char metric[API_BATCH_NAME_MAX];
  double max, min;
} constraint_in;
enum { C_METRIC, C_MAX, C_MIN };
static const api_row constraint_rows[] = {
    {.key = "metric",
     .type = API_T_STR,
     .flags = API_REQ | API_NONEMPTY,
     .unit = "",
     .off = offsetof(constraint_in, metric),
     .size = API_BATCH_NAME_MAX,
     .hint = "a number of the run summary, e.g. control.P_max_W"},
    API_NUM("max", constraint_in, max, 0, -INFINITY, INFINITY, 0, "unit of the metric"),
    API_NUM("min", constraint_in, min, 0, -INFINITY, INFINITY, 0, "unit of the metric"),
};
static const api_table constraint_table = BATCH_TABLE(constraint_rows);

/* ---- the search ---- */

static void parse_constraint(void *user, const cJSON *o, const char *at, int i) {
  api_batch_pctx *c = user;
  api_errors *e = c->e;
  api_batch_constraint *k = &c->b->constraints[i];
  if (!cJSON_IsObject(o)) {
    api_errors_add(e, at, "must be an object {metric, max | min}, not %s", api_type_name(o));
    c->bad = 1;
    return;
  }
  const int n0 = e->n;
  const cJSON *f[API_FOUND_MAX];
  constraint_in in;
  memset(&in, 0, sizeof in);
  api_fields_object(e, o, at, &constraint_table, &in, f);
  int hm = api_batch_has(e, n0, at, f[C_METRIC], "metric");
  int hl = api_batch_has(e, n0, at, f[C_MIN], "min"),
      hh = api_batch_has(e, n0, at, f[C_MAX], "max");
  if (hm != 1 || hl < 0 || hh < 0) {
    c->bad = 1;
    return;
  }
  api_batch_copy_name(k->metric, sizeof k->metric, in.metric);
  if ((hl == 1) == (hh == 1)) {
    api_errors_add(e, at, "needs exactly one of max (metric <= max) and min (metric >= min)");
    c->bad = 1;
    return;
  }
  k->upper = hh == 1;
  k->limit = hh == 1 ? in.max : in.min;
}

static void parse_param(void *user, const cJSON *o, const char *at, int i) {
  api_batch_pctx *c = user;
  api_errors *e = c->e;
  api_batch_param *p = &c->b->params[i];
  if (!cJSON_IsObject(o)) {
    api_errors_add(e, at, "must be an object {pointer, min, max, initial}, not %s",
                   api_type_name(o));
    c->bad = 1;
    return;
  }
  const int n0 = e->n;
  const cJSON *f[API_FOUND_MAX];
  api_fields_object(e, o, at, &param_table, p, f);
  if (api_batch_has(e, n0, at, f[P_POINTER], "pointer") != 1) {
    c->bad = 1;
    return;
  }
  if (!f[P_NAME]) api_batch_copy_name(p->name, sizeof p->name, p->pointer);
  if (api_batch_has(e, n0, at, f[P_MIN], "min") != 1 ||
      api_batch_has(e, n0, at, f[P_MAX], "max") != 1) {
    c->bad = 1;
    return;
  }
  char ptr[API_POINTER_MAX];
  if (!(p->max > p->min)) {
    api_pointer_key(ptr, at, "max");
    api_errors_add(e, ptr, "must be > min (%g)", p->min);
    c->bad = 1;
    return;
  }
  p->initial = 0.5 * (p->min + p->max);
  api_pointer_key(ptr, at, "initial");
  if (f[P_INITIAL] &&
      !api_fields_value_in(e, &initial_row, p->min, p->max, f[P_INITIAL], ptr, &p->initial))
    c->bad = 1;
}

int api_batch_parse_search(api_batch_pctx *c, const cJSON *s) {
  api_batch *b = c->b;
  api_errors *e = c->e;
  b->initial_step = 0.25;
  b->tolerance = 1e-3;
  const int n0 = e->n;
  const cJSON *f[API_FOUND_MAX];
  api_fields_object(e, s, "/search", &search_table, b, f);
  b->maximise &= 1; /* "maximize" is "maximise" */
  if (!f[S_PARAMETERS]) return -1;
  int n = api_fields_array(e, f[S_PARAMETERS], "/search/parameters", 1, API_BATCH_MAX_PARAMS,
                           "parameters", NULL, NULL);
  if (n < 0) return -1;
  c->bad = 0;
  api_fields_each(f[S_PARAMETERS], "/search/parameters", n, parse_param, c);
  b->n_params = n;
  if (f[S_CONSTRAINTS]) {
    n = api_fields_array(e, f[S_CONSTRAINTS], "/search/constraints", 0, API_BATCH_MAX_CONSTR,
                         "constraints", NULL, NULL);
    if (n < 0) return -1;
    api_fields_each(f[S_CONSTRAINTS], "/search/constraints", n, parse_constraint, c);
    b->n_constraints = n;
  }
  if (c->bad || e->n != n0) return -1;
  const double budget = b->budget_runs, seeds = b->realisations;
  if (budget > c->limit) {
    api_errors_add(e, "/search/budget_runs", "%.0f runs is more than the %g allowed", budget,
                   c->limit);
    return -1;
  }
  if (budget < seeds * (b->n_params + 1)) {
    api_errors_add(e, "/search/budget_runs",
                   "must be at least seeds x (parameters + 1) = %.0f (one simplex)",
                   seeds * (b->n_params + 1));
    return -1;
  }
  return 0;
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
      plan->x[c * n + p] = api_batch_round15(pp->min + s.u[c * n + p] * (pp->max - pp->min));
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
