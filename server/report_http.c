/* server/report_http.c - report and bundle of a run over HTTP (see report_http.h). */
#include "server/report_http.h"

#include <math.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "render/render.h"
#include "server/report.h"
#include "server/traj.h"

#define REPORT_VIEWS 4

struct report_job {
  rhttp_job *views[REPORT_VIEWS];
  int submit[REPORT_VIEWS]; /* the views to draw (cache misses) */
  rhttp_pool *rp;
  atomic_int pending;
  int bundle;
  void (*done)(void *arg);
  void *arg;
  /* copies of what the page shows */
  char *name, *id, *status, *labels, *note, *created, *finished, *scenario, *result, *error;
  char *run_json, *csv_path;
  double created_s;
  char *html;
  size_t html_len;
  zipw *zip;
};

static char *dup_or_null(const char *s) {
  return s ? strdup(s) : NULL;
}

static const char *size_arg(void *u, const char *name) {
  (void)u;
  if (strcmp(name, "width") == 0) return "960";
  if (strcmp(name, "height") == 0) return "540";
  return NULL;
}

/* Every view is done: the plots, the page and the archive. On the last render thread
 * (or the HTTP thread when every view was cached). */
static const traj_query all_csv = {
    .format = TRAJ_CSV, .t0_s = -INFINITY, .t1_s = INFINITY, .stride = 1};

static ssize_t csv_read(void *tr, char *buf, size_t max) {
  return traj_read(tr, buf, max);
}

static void csv_close(void *tr) {
  traj_close(tr);
}

static void build(report_job *j) {
  static const char *const vnames[REPORT_VIEWS] = {"system", "profile", "track", "attitude"};
  report_png views[REPORT_VIEWS], plots[REPORT_MAX_PLOTS];
  int nv = 0;
  for (int i = 0; i < REPORT_VIEWS; i++) {
    rhttp_job *v = j->views[i];
    if (!v || v->out.status != 200 || !v->png) continue;
    views[nv].png = v->png;
    views[nv].len = v->len;
    snprintf(views[nv].title, sizeof views[nv].title, "%s view at t = %.6g s", vnames[i],
             v->t_used_s);
    nv++;
  }
  int np = report_plots(j->csv_path, j->result, plots, REPORT_MAX_PLOTS);
  if (np < 0) np = 0;
  report_input in = {.name = j->name,
                     .id = j->id,
                     .status = j->status,
                     .labels = j->labels,
                     .note = j->note,
                     .created = j->created,
                     .finished = j->finished,
                     .scenario = j->scenario,
                     .result = j->result,
                     .error = j->error,
                     .views = views,
                     .n_views = nv,
                     .plots = plots,
                     .n_plots = np};
  j->html = report_html(&in, &j->html_len);
  if (j->bundle && j->html) {
    zipw *z = zipw_new(j->created_s);
    int bad = !z;
    if (!bad) bad |= zipw_add_mem(z, "run.json", j->run_json, strlen(j->run_json));
    if (!bad) bad |= zipw_add_mem(z, "scenario.json", j->scenario, strlen(j->scenario));
    if (!bad && j->result) bad |= zipw_add_mem(z, "result.json", j->result, strlen(j->result));
    if (!bad && j->error) bad |= zipw_add_mem(z, "error.json", j->error, strlen(j->error));
    traj_reader *tr = NULL; /* the run's file as CSV (any stored format) */
    if (!bad && traj_open(j->csv_path, &all_csv, &tr, NULL, 0) == TRAJ_OK)
      bad |= zipw_add_stream(z, "trajectory.csv", csv_read, csv_close, tr);
    for (int i = 0; i < REPORT_VIEWS && !bad; i++) {
      rhttp_job *v = j->views[i];
      if (!v || v->out.status != 200 || !v->png) continue;
      char fn[32];
      snprintf(fn, sizeof fn, "%s.png", vnames[i]);
      bad |= zipw_add_mem(z, fn, v->png, v->len);
    }
    if (!bad) bad |= zipw_add_mem(z, "report.html", j->html, j->html_len);
    if (bad) {
      zipw_free(z);
      z = NULL;
    }
    j->zip = z;
  }
  for (int i = 0; i < np; i++)
    free(plots[i].png);
}

static void view_done(void *arg) {
  report_job *j = arg;
  if (atomic_fetch_sub(&j->pending, 1) != 1) return;
  build(j);
  j->done(j->arg);
}

report_job *report_job_start(rhttp_pool *rp, const report_run_info *info, int bundle,
                             void (*done)(void *arg), void *arg, int *ready) {
  *ready = 0;
  report_job *j = calloc(1, sizeof *j);
  if (!j) return NULL;
  const store_run *r = info->run;
  j->bundle = bundle;
  j->done = done;
  j->arg = arg;
  j->created_s = r->created_s;
  j->name = strdup(r->name);
  j->id = strdup(r->id);
  j->status = strdup(run_state_names[r->state]);
  j->labels = dup_or_null(r->labels);
  j->note = dup_or_null(r->note);
  j->created = dup_or_null(info->created);
  j->finished = dup_or_null(info->finished);
  j->scenario = strdup(r->scenario ? r->scenario : "");
  j->result = r->state == RUN_SUCCEEDED ? dup_or_null(r->result) : NULL;
  j->error = dup_or_null(r->error);
  j->run_json = strdup(info->run_json ? info->run_json : "{}");
  j->csv_path = strdup(info->csv_path);
  if (!j->name || !j->id || !j->status || !j->scenario || !j->run_json || !j->csv_path) {
    report_job_free(j);
    return NULL;
  }
  /* the views: only a run with rows can be drawn */
  int n_submit = 0;
  if (r->state != RUN_QUEUED) {
    for (int i = 0; i < REPORT_VIEWS; i++) {
      rhttp_params p;
      api_errors errs = {0};
      rhttp_parse_params(i, size_arg, NULL, &p, &errs);
      j->views[i] = rhttp_job_new(r->id, j->scenario, run_state_terminal(r->state), &p);
      if (!j->views[i]) continue;
      j->views[i]->out.done = view_done;
      j->views[i]->out.done_arg = j;
      if (rhttp_prepare(rp, j->views[i], NULL) == RHTTP_RENDER) {
        j->submit[i] = 1;
        n_submit++;
      }
    }
  }
  if (n_submit == 0) {
    build(j);
    *ready = 1;
    return j;
  }
  atomic_store(&j->pending, n_submit);
  j->rp = rp;
  return j;
}

void report_job_submit(report_job *j) {
  for (int i = 0; i < REPORT_VIEWS; i++)
    if (j->submit[i]) rhttp_submit(j->rp, j->views[i]);
}

const char *report_job_html(const report_job *j, size_t *len) {
  *len = j->html_len;
  return j->html;
}

zipw *report_job_take_zip(report_job *j) {
  zipw *z = j->zip;
  j->zip = NULL;
  return z;
}

void report_job_free(report_job *j) {
  if (!j) return;
  for (int i = 0; i < REPORT_VIEWS; i++)
    rhttp_job_free(j->views[i]);
  free(j->name);
  free(j->id);
  free(j->status);
  free(j->labels);
  free(j->note);
  free(j->created);
  free(j->finished);
  free(j->scenario);
  free(j->result);
  free(j->error);
  free(j->run_json);
  free(j->csv_path);
  free(j->html);
  zipw_free(j->zip);
  free(j);
}
