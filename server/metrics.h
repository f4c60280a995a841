/* server/metrics.h - counters for /metrics (Prometheus text exposition format 0.0.4).
 *
 * Thread-safe: HTTP threads count requests and problems, workers count finished runs.
 * Label values are static strings (route templates, problem slugs, state names), so
 * the tables hold pointers and never copy.
 */
#ifndef SERVER_METRICS_H
#define SERVER_METRICS_H

#include <stddef.h>

#include "server/store.h"

typedef struct metrics metrics;

metrics *metrics_create(void);
void metrics_free(metrics *m);

/* One HTTP response: method and route are static strings ("GET", "/v1/runs/{id}"). */
void metrics_http(metrics *m, const char *method, const char *route, int code);
/* The time from a request's first byte of headers being handled to its response being
 * queued (s), by route template (static string). */
void metrics_http_duration(metrics *m, const char *route, double seconds);
/* One problem+json error: slug is static ("validation", "not-found", ...). */
void metrics_problem(metrics *m, const char *slug);
/* One run leaving the running state, with its wall time (s). */
void metrics_run_finished(metrics *m, run_state st, double wall_s);

/* One render request of /render/{view}.png: result 1 = served from the cache, 0 =
 * rendered (wall_s its render time), -1 = refused (queue full, stopping). */
void metrics_render_done(metrics *m, int result, double wall_s);

typedef struct metrics_gauges {
  long runs[RUN_STATE_COUNT]; /* runs in the store by state */
  int queue_depth;            /* runs waiting in the queue */
  int queue_capacity;
  int workers;
  int workers_busy;
  int sse_clients;
  int render_threads;        /* render threads with a working context */
  int render_queue_depth;    /* renders waiting for a thread */
  double render_cache_bytes; /* bytes of PNGs in the render cache */
  int http_connections;      /* open HTTP connections */
  /* connections closed by the guard: headers deadline, body deadline, pressure */
  unsigned long long http_dropped[3];
  const char *replica; /* this replica's name (NULL = none) */
  const char *store;   /* the store backend ("sqlite", "postgres") */
} metrics_gauges;

/* Renders everything into a new NUL-terminated buffer (caller frees). */
char *metrics_render(metrics *m, const metrics_gauges *g, size_t *len);

#endif
