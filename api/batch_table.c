/* api/batch_table.c - a batch's results (api/batch.h): the table (JSON and CSV), exact
 * number printing, Monte Carlo statistics per cell and the search's best point. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/batch_in.h"
#include "api/numtext.h"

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
      char t[API_NUMTEXT_MAX];
      api_numtext(it->valuedouble, t);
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
  return cJSON_Duplicate(cJSON_GetArrayItem(b->axes[a].values, api_batch_axis_index(b, cell, a)),
                         1);
}

static unsigned long long run_seed(const api_batch *b, int i) {
  if (b->has_mc || b->kind == API_BATCH_SEARCH)
    return api_batch_seed(b->base_seed, i % b->realisations);
  return api_batch_base_seed(b->base);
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
  char t[API_NUMTEXT_MAX];
  api_numtext(v, t);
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
