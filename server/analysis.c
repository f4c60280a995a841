/* server/analysis.c - synchronous analyses on the pool (see analysis.h for the design). */
#define _GNU_SOURCE /* POLLRDHUP */
#include "server/analysis.h"

#include <errno.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#include <cjson/cJSON.h>

#include "api/design.h"
#include "api/runner.h"
#include "api/stability.h"
#include "sim/statics.h"

/* Largest network solved synchronously: dense Newton costs O((3 n_free)^3) per iteration
 * (docs/operations.md has the measured cost). Larger ones: submit a run. */
#define SYNC_STATICS_MAX_FREE 500
/* The stability analysis adds a dense eigenproblem of 6 n_free (+ 6 per body) states, O(n^3):
 * 200 free nodes (1200 states, an 11.5 MB Jacobian). */
#define SYNC_STABILITY_MAX_FREE 200

static const char *const kind_what[ANALYSIS_KIND_COUNT] = {"design", "statics",
                                                           "stability analyses"};

analysis_job *analysis_job_new(analysis_kind kind, const char *body, size_t len,
                               const server_limits *limits, double budget_s, int client_fd) {
  analysis_job *j = calloc(1, sizeof *j);
  if (!j) return NULL;
  j->body = malloc(len + 1);
  if (!j->body) {
    free(j);
    return NULL;
  }
  if (len) memcpy(j->body, body, len);
  j->body[len] = 0;
  j->len = len;
  j->kind = kind;
  j->limits = *limits;
  j->budget_s = budget_s > 0 ? budget_s : 10.0;
  j->client_fd = client_fd;
  return j;
}

void analysis_job_free(analysis_job *j) {
  if (!j) return;
  free(j->body);
  free(j->json);
  free(j->errs);
  free(j);
}

static void set_json(analysis_job *j, cJSON *o) {
  j->json = cJSON_PrintUnformatted(o);
  cJSON_Delete(o);
  if (j->json)
    j->out.status = 200;
  else
    outcome_problem(&j->out, 500, "internal", "Internal server error", "out of memory");
}

/* 1 when the peer has closed the connection (EOF or an error on the socket). */
static int client_gone(int fd) {
  if (fd < 0) return 0;
  struct pollfd pf = {.fd = fd, .events = POLLIN | POLLRDHUP};
  if (poll(&pf, 1, 0) <= 0) return 0;
  if (pf.revents & (POLLERR | POLLHUP | POLLNVAL | POLLRDHUP)) return 1;
  char c;
  ssize_t n = recv(fd, &c, 1, MSG_PEEK | MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

/* The statics' cancel hook: the pool's flag, the budget, the client. */
static int job_stop(void *user) {
  analysis_job *j = user;
  if (atomic_load(&j->task.cancel) != POOL_CANCEL_NONE) return 1;
  double now = pool_mono_now();
  int why = POOL_CANCEL_NONE;
  if (now > j->deadline_s)
    why = POOL_CANCEL_DEADLINE;
  else if (now - j->last_peek_s >= 0.02) {
    j->last_peek_s = now;
    if (client_gone(j->client_fd)) why = POOL_CANCEL_DISCONNECT;
  }
  if (why == POOL_CANCEL_NONE) return 0;
  int none = POOL_CANCEL_NONE;
  atomic_compare_exchange_strong(&j->task.cancel, &none, why);
  return 1;
}

static void validation_problem(analysis_job *j, const char *what, const char *noun) {
  int n = j->errs ? j->errs->n : 0;
  outcome_problem(&j->out, 400, "validation", what, "the %s has %d error%s%s", noun, n,
                  n == 1 ? "" : "s", j->errs && j->errs->truncated ? " (list truncated)" : "");
}

/* The text-in analyses (design, single-tether statics): fast, not interruptible. */
static void run_text(analysis_job *j, int (*fn)(const char *, size_t, cJSON **, api_errors *)) {
  cJSON *out = NULL;
  if (fn(j->body, j->len, &out, j->errs) != 0) {
    if (j->errs->n == 0) api_errors_add(j->errs, "", "the request is not valid");
    validation_problem(j, "Invalid request", "request");
    return;
  }
  set_json(j, out);
}

static void run_scenario(analysis_job *j) {
  api_scenario *sc = NULL;
  if (api_scenario_parse(j->body, j->len, &sc, j->errs) != 0) {
    if (j->errs->n == 0) api_errors_add(j->errs, "", "the scenario is not valid");
    validation_problem(j, "Invalid scenario", "scenario");
    return;
  }
  if (server_limits_check(&j->limits, sc, j->errs)) {
    api_scenario_free(sc);
    validation_problem(j, "Invalid scenario", "scenario");
    return;
  }
  long max_free = j->kind == ANALYSIS_STABILITY ? SYNC_STABILITY_MAX_FREE : SYNC_STATICS_MAX_FREE;
  long n_free = 0;
  for (int i = 0; i < sc->system.n_points; i++)
    n_free += sc->system.points[i].kind == SIM_POINT_FREE;
  for (int i = 0; i < sc->system.n_lines; i++)
    n_free += sc->system.lines[i].n_elements - 1;
  if (n_free > max_free) {
    api_scenario_free(sc);
    api_errors_add(j->errs, "/lines",
                   "the network has %ld free nodes; synchronous %s take at most %ld (submit a "
                   "run: it starts from the static equilibrium)",
                   n_free, kind_what[j->kind], max_free);
    outcome_problem(&j->out, 422, "too-large", "Too large to solve now", "%s", "");
    j->out.detail[0] = 0;
    return;
  }
  sc->relax.cancel = (sim_cancel){.stop = job_stop, .user = j};
  sc->control.inverse.statics.relax.cancel = sc->relax.cancel;
  cJSON *out = NULL;
  sim_error err = {0};
  int rc = j->kind == ANALYSIS_STABILITY ? api_stability(sc, &out, &err)
                                         : api_statics_network(sc, &out, &err);
  api_scenario_free(sc);
  int why = atomic_load(&j->task.cancel);
  if (rc == 0 && why == POOL_CANCEL_NONE) {
    set_json(j, out);
    return;
  }
  cJSON_Delete(out);
  j->errs->n = 0; /* no validation errors in these replies */
  if (rc == SIM_CANCELLED || why != POOL_CANCEL_NONE) {
    j->cancel_reason = why;
    if (why == POOL_CANCEL_SHUTDOWN) {
      outcome_problem(&j->out, 503, "shutting-down", "Shutting down",
                      "the server is stopping; the %s was abandoned", kind_what[j->kind]);
      j->out.retry_after_s = 5;
    } else if (why == POOL_CANCEL_DISCONNECT) {
      outcome_problem(&j->out, 503, "client-gone", "Client gone",
                      "the client closed the connection");
    } else {
      outcome_problem(&j->out, 503, "analysis-timeout", "Analysis budget exceeded",
                      "the %s took more than this server's budget of %g s of wall time "
                      "(--analysis-timeout) and was stopped; submit a run (POST /v1/runs, it "
                      "starts from the static equilibrium with no time limit), or make the "
                      "network smaller",
                      kind_what[j->kind], j->budget_s);
    }
  } else if (rc == SIM_ENOMEM) {
    outcome_problem(&j->out, 500, "internal", "Internal server error", "out of memory");
  } else {
    outcome_problem(&j->out, 422, "no-equilibrium", "No static equilibrium", "%s: %s", err.where,
                    err.message);
  }
}

static void job_run(pool_task *t, void **local) {
  (void)local;
  analysis_job *j = (analysis_job *)t;
  double t0 = pool_mono_now();
  j->deadline_s = t0 + j->budget_s;
  j->last_peek_s = t0;
  j->errs = calloc(1, sizeof *j->errs);
  if (!j->errs) {
    outcome_problem(&j->out, 500, "internal", "Internal server error", "out of memory");
    return;
  }
  if (atomic_load(&t->cancel) == POOL_CANCEL_SHUTDOWN) {
    outcome_problem(&j->out, 503, "shutting-down", "Shutting down", "the server is stopping");
    j->out.retry_after_s = 5;
    return;
  }
  if (j->kind == ANALYSIS_DESIGN) {
    run_text(j, api_design_json);
  } else if (j->kind == ANALYSIS_STATICS) {
    /* "kind": "statics" is the single-tether analysis; a scenario gets the network statics */
    cJSON *root = cJSON_ParseWithLengthOpts(j->body, j->len, NULL, 0);
    int single = root && cJSON_IsObject(root) && cJSON_GetObjectItemCaseSensitive(root, "kind");
    cJSON_Delete(root);
    if (single)
      run_text(j, api_statics_json);
    else
      run_scenario(j);
  } else {
    run_scenario(j);
  }
  j->wall_s = pool_mono_now() - t0;
}

static void job_done(pool_task *t) {
  analysis_job *j = (analysis_job *)t;
  outcome_done(&j->out); /* the last touch: the connection may free j at once */
}

static void job_dropped(pool_task *t) {
  analysis_job *j = (analysis_job *)t;
  outcome_problem(&j->out, 503, "shutting-down", "Shutting down", "the server is stopping");
  j->out.retry_after_s = 5;
  outcome_done(&j->out);
}

pool_lane_config analysis_lane_config(int threads, int queue_max) {
  return (pool_lane_config){.threads = threads < 1 ? 1 : threads,
                            .queue_max = queue_max < 1 ? 1 : queue_max,
                            .dropped = job_dropped,
                            .local_free = NULL,
                            .low_priority = 0}; /* a user waits: normal CPU share */
}

void analysis_submit(task_pool *p, analysis_job *j) {
  j->task.lane = POOL_LANE_ANALYSIS;
  j->task.priority = POOL_PRIO_INTERACTIVE;
  j->task.run = job_run;
  j->task.done = job_done;
  int rc = pool_submit(p, &j->task, 0);
  if (rc == POOL_OK) return;
  if (rc == POOL_STOPPING) {
    outcome_problem(&j->out, 503, "shutting-down", "Shutting down", "the server is stopping");
    j->out.retry_after_s = 5;
  } else {
    pool_lane_stats ls;
    pool_stats(p, POOL_LANE_ANALYSIS, &ls);
    j->out.retry_after_s = pool_retry_after_s(p, POOL_LANE_ANALYSIS, 60);
    outcome_problem(&j->out, 503, "analysis-busy", "Analyses busy",
                    "%d analyses are running and %d waiting (the limit); retry in %d s", ls.running,
                    ls.queued, j->out.retry_after_s);
  }
  outcome_done(&j->out);
}
