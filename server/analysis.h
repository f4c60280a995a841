/* server/analysis.h - the synchronous analyses (POST /v1/design, /v1/statics,
 * /v1/stability) on the analysis lane of the server's pool.
 *
 * DESIGN
 * A network statics of a 500-element tether takes minutes of CPU (docs/operations.md has
 * the measured cost per node), so no analysis runs on a libmicrohttpd thread: the handler
 * turns the body into an analysis_job, suspends its connection and submits the job to the
 * pool's analysis lane (a few threads, a short bounded queue: full -> 503 + Retry-After).
 * The pool thread parses and validates the body (the server's limits included), solves,
 * and stores the outcome (the 200 JSON text, or a problem: server/outcome.h, plus the
 * errors) in the job, then calls done, which resumes the connection; http.c replies from
 * the job through its one error path.
 *
 * Budget and cancel: the statics, relaxation and inverse statics poll a sim_cancel hook
 * (sim/statics.h) that says stop when the task's pool flag is set (shutdown), when the
 * wall-clock budget (--analysis-timeout, counted from the start on the pool thread) has
 * passed, or when the client has closed its connection (a non-blocking peek at the socket,
 * at most every 20 ms). Stopped: 503 analysis-timeout / shutting-down; a disconnected
 * client gets nothing (nobody is listening). The eigen-solve of /v1/stability (LAPACK,
 * bounded by its 200 free nodes) and the single-tether design/statics requests (closed
 * form and marching, milliseconds) are not interruptible; the budget is checked after them.
 *
 * Threads: analysis_job_new/free on HTTP threads; the job is touched by one pool thread
 * between pool_submit and done.
 */
#ifndef SERVER_ANALYSIS_H
#define SERVER_ANALYSIS_H

#include <stddef.h>

#include "api/scenario.h"
#include "server/limits.h"
#include "server/outcome.h"
#include "server/pool.h"

typedef enum {
  ANALYSIS_DESIGN,    /* POST /v1/design */
  ANALYSIS_STATICS,   /* POST /v1/statics: "kind": "statics" single tether, or a scenario */
  ANALYSIS_STABILITY, /* POST /v1/stability */
  ANALYSIS_KIND_COUNT
} analysis_kind;

typedef struct analysis_job {
  pool_task task; /* on the analysis lane */
  /* in */
  analysis_kind kind;
  char *body; /* request body (owned), NUL-terminated */
  size_t len;
  server_limits limits;
  double budget_s; /* wall-clock budget on the pool thread (s) */
  int client_fd;   /* the connection's socket, peeked for a disconnect; -1 = none */
  /* out */
  task_outcome out;  /* 200 or the problem; done resumes the request */
  char *json;        /* 200: the answer (owned) */
  api_errors *errs;  /* validation errors, pointers into the body (owned; NULL = none) */
  double wall_s;     /* time on the pool thread (s) */
  int cancel_reason; /* pool_cancel that stopped it, 0 = none */
  double deadline_s, last_peek_s; /* monotonic (s), pool thread only */
} analysis_job;

/* The analysis lane: threads, queue_max waiting requests. */
pool_lane_config analysis_lane_config(int threads, int queue_max);

/* A job for body (copied). NULL when out of memory. */
analysis_job *analysis_job_new(analysis_kind kind, const char *body, size_t len,
                               const server_limits *limits, double budget_s, int client_fd);
void analysis_job_free(analysis_job *j);

/* Queues j on p's analysis lane. On refusal (queue full: 503 analysis-busy with
 * Retry-After from the lane's drain rate; stopping: 503 shutting-down) the outcome is set
 * and done is called before this returns. */
void analysis_submit(task_pool *p, analysis_job *j);

#endif
