/* server/metrics.c - fixed tables of labelled counters under one mutex. */
#include "server/metrics.h"

#include <dirent.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "api/provenance.h"

#define METRICS_MAX_SERIES 256
static const double run_buckets[] = {0.1, 0.5, 1, 5, 10, 30, 60, 300, 1800};
#define N_BUCKETS (sizeof run_buckets / sizeof run_buckets[0])
static const double render_buckets[] = {0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 5};
#define N_RBUCKETS (sizeof render_buckets / sizeof render_buckets[0])
static const double http_buckets[] = {0.001, 0.005, 0.01, 0.025, 0.05, 0.1,
                                      0.25,  0.5,   1,    2.5,   5,    10};
#define N_HBUCKETS         (sizeof http_buckets / sizeof http_buckets[0])
#define METRICS_MAX_ROUTES 64

typedef struct duration_series {
  const char *route;
  unsigned long long bucket[N_HBUCKETS], n;
  double sum;
} duration_series;

typedef struct http_series {
  const char *method;
  const char *route;
  int code;
  unsigned long long n;
} http_series;

typedef struct problem_series {
  const char *slug;
  unsigned long long n;
} problem_series;

struct metrics {
  pthread_mutex_t mu;
  int n_http, n_problem;
  http_series http[METRICS_MAX_SERIES];
  problem_series problem[METRICS_MAX_SERIES];
  unsigned long long runs_finished[RUN_STATE_COUNT];
  unsigned long long run_bucket[N_BUCKETS];
  unsigned long long run_count;
  double run_sum;
  unsigned long long render_hits, render_misses, render_refused;
  unsigned long long render_bucket[N_RBUCKETS];
  double render_sum;
  int n_dur;
  duration_series dur[METRICS_MAX_ROUTES];
  double start_unix_s; /* process_start_time_seconds: when the metrics (the server) began */
};

metrics *metrics_create(void) {
  metrics *m = calloc(1, sizeof *m);
  if (!m) return NULL;
  pthread_mutex_init(&m->mu, NULL);
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  m->start_unix_s = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
  return m;
}

void metrics_free(metrics *m) {
  if (!m) return;
  pthread_mutex_destroy(&m->mu);
  free(m);
}

void metrics_http(metrics *m, const char *method, const char *route, int code) {
  pthread_mutex_lock(&m->mu);
  int i = 0;
  while (i < m->n_http && !(m->http[i].code == code && strcmp(m->http[i].route, route) == 0 &&
                            strcmp(m->http[i].method, method) == 0))
    i++;
  if (i == m->n_http && m->n_http < METRICS_MAX_SERIES)
    m->http[m->n_http++] = (http_series){method, route, code, 0};
  if (i < m->n_http) m->http[i].n++;
  pthread_mutex_unlock(&m->mu);
}

void metrics_http_duration(metrics *m, const char *route, double seconds) {
  pthread_mutex_lock(&m->mu);
  int i = 0;
  while (i < m->n_dur && m->dur[i].route != route && strcmp(m->dur[i].route, route) != 0)
    i++;
  if (i == m->n_dur && m->n_dur < METRICS_MAX_ROUTES) m->dur[m->n_dur++].route = route;
  if (i < m->n_dur) {
    duration_series *d = &m->dur[i];
    for (size_t k = 0; k < N_HBUCKETS; k++)
      d->bucket[k] += seconds <= http_buckets[k];
    d->n++;
    d->sum += seconds;
  }
  pthread_mutex_unlock(&m->mu);
}

void metrics_problem(metrics *m, const char *slug) {
  pthread_mutex_lock(&m->mu);
  int i = 0;
  while (i < m->n_problem && strcmp(m->problem[i].slug, slug) != 0)
    i++;
  if (i == m->n_problem && m->n_problem < METRICS_MAX_SERIES)
    m->problem[m->n_problem++] = (problem_series){slug, 0};
  if (i < m->n_problem) m->problem[i].n++;
  pthread_mutex_unlock(&m->mu);
}

void metrics_run_finished(metrics *m, run_state st, double wall_s) {
  pthread_mutex_lock(&m->mu);
  m->runs_finished[st]++;
  for (size_t b = 0; b < N_BUCKETS; b++)
    if (wall_s <= run_buckets[b]) m->run_bucket[b]++;
  m->run_count++;
  m->run_sum += wall_s;
  pthread_mutex_unlock(&m->mu);
}

void metrics_render_done(metrics *m, int result, double wall_s) {
  if (!m) return;
  pthread_mutex_lock(&m->mu);
  if (result > 0) {
    m->render_hits++;
  } else if (result < 0) {
    m->render_refused++;
  } else {
    m->render_misses++;
    for (size_t b = 0; b < N_RBUCKETS; b++)
      if (wall_s <= render_buckets[b]) m->render_bucket[b]++;
    m->render_sum += wall_s;
  }
  pthread_mutex_unlock(&m->mu);
}

typedef struct sbuf {
  char *p;
  size_t len, cap;
} sbuf;

static void sb_printf(sbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void sb_printf(sbuf *b, const char *fmt, ...) {
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int n = b->p ? vsnprintf(b->p + b->len, b->cap - b->len, fmt, ap) : -1;
    va_end(ap);
    if (n >= 0 && (size_t)n < b->cap - b->len) {
      b->len += (size_t)n;
      return;
    }
    size_t cap = b->cap ? 2 * b->cap : 8192;
    while (n >= 0 && cap < b->len + (size_t)n + 1)
      cap *= 2;
    char *q = realloc(b->p, cap);
    if (!q) return;
    b->p = q;
    b->cap = cap;
  }
}

/* The process's own figures from /proc (Linux): resident and virtual memory, CPU time,
 * open descriptors and their limit, in the Prometheus client libraries' names. */
static void process_metrics(sbuf *b, double start_unix_s) {
  long page = sysconf(_SC_PAGESIZE);
  unsigned long long vm = 0, rss = 0;
  FILE *f = fopen("/proc/self/statm", "r");
  if (f) {
    if (fscanf(f, "%llu %llu", &vm, &rss) != 2) vm = rss = 0;
    fclose(f);
  }
  struct rusage ru;
  double cpu = 0;
  if (getrusage(RUSAGE_SELF, &ru) == 0)
    cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
          (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
  int fds = 0;
  DIR *d = opendir("/proc/self/fd");
  if (d) {
    struct dirent *e;
    while ((e = readdir(d)))
      fds += e->d_name[0] != '.';
    closedir(d);
    fds--; /* the directory's own descriptor */
  }
  struct rlimit rl;
  double maxfds = getrlimit(RLIMIT_NOFILE, &rl) == 0 ? (double)rl.rlim_cur : 0;
  sb_printf(b,
            "# HELP process_resident_memory_bytes Resident memory size in bytes.\n"
            "# TYPE process_resident_memory_bytes gauge\nprocess_resident_memory_bytes %llu\n"
            "# HELP process_virtual_memory_bytes Virtual memory size in bytes.\n"
            "# TYPE process_virtual_memory_bytes gauge\nprocess_virtual_memory_bytes %llu\n"
            "# HELP process_cpu_seconds_total User and system CPU time spent in seconds.\n"
            "# TYPE process_cpu_seconds_total counter\nprocess_cpu_seconds_total %.6f\n"
            "# HELP process_open_fds Number of open file descriptors.\n"
            "# TYPE process_open_fds gauge\nprocess_open_fds %d\n"
            "# HELP process_max_fds Maximum number of open file descriptors.\n"
            "# TYPE process_max_fds gauge\nprocess_max_fds %.0f\n"
            "# HELP process_start_time_seconds Start time of the process since unix epoch in "
            "seconds.\n# TYPE process_start_time_seconds gauge\nprocess_start_time_seconds "
            "%.3f\n",
            rss * (unsigned long long)page, vm * (unsigned long long)page, cpu, fds, maxfds,
            start_unix_s);
  sb_printf(b,
            "# HELP aerotether_build_info The running build (value 1).\n"
            "# TYPE aerotether_build_info gauge\naerotether_build_info{version=\"%s\"} 1\n",
            api_version());
}

char *metrics_render(metrics *m, const metrics_gauges *g, size_t *len) {
  sbuf b = {0};
  process_metrics(&b, m->start_unix_s);
  if (g->replica)
    sb_printf(&b,
              "# HELP aerotether_replica_info This replica's name and store backend.\n"
              "# TYPE aerotether_replica_info gauge\n"
              "aerotether_replica_info{replica=\"%s\",store=\"%s\"} 1\n",
              g->replica, g->store ? g->store : "");
  sb_printf(&b,
            "# HELP aerotether_runs Runs in the store by state.\n# TYPE aerotether_runs gauge\n");
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    sb_printf(&b, "aerotether_runs{state=\"%s\"} %ld\n", run_state_names[k], g->runs[k]);
  sb_printf(&b,
            "# HELP aerotether_queue_depth Runs waiting for a worker.\n"
            "# TYPE aerotether_queue_depth gauge\naerotether_queue_depth %d\n",
            g->queue_depth);
  sb_printf(&b,
            "# HELP aerotether_queue_capacity Queue length limit (429 beyond).\n"
            "# TYPE aerotether_queue_capacity gauge\naerotether_queue_capacity %d\n",
            g->queue_capacity);
  sb_printf(&b,
            "# HELP aerotether_workers Worker threads.\n# TYPE aerotether_workers gauge\n"
            "aerotether_workers %d\n",
            g->workers);
  sb_printf(&b,
            "# HELP aerotether_workers_busy Workers running a simulation.\n"
            "# TYPE aerotether_workers_busy gauge\naerotether_workers_busy %d\n",
            g->workers_busy);
  sb_printf(&b,
            "# HELP aerotether_sse_clients Open event streams.\n"
            "# TYPE aerotether_sse_clients gauge\naerotether_sse_clients %d\n",
            g->sse_clients);
  sb_printf(&b,
            "# HELP aerotether_render_threads Render threads with a working GL context.\n"
            "# TYPE aerotether_render_threads gauge\naerotether_render_threads %d\n"
            "# HELP aerotether_render_queue_depth Renders waiting for a render thread.\n"
            "# TYPE aerotether_render_queue_depth gauge\naerotether_render_queue_depth %d\n"
            "# HELP aerotether_render_cache_bytes Bytes of PNGs in the render cache.\n"
            "# TYPE aerotether_render_cache_bytes gauge\naerotether_render_cache_bytes %.0f\n",
            g->render_threads, g->render_queue_depth, g->render_cache_bytes);
  sb_printf(&b,
            "# HELP aerotether_http_connections Open HTTP connections.\n"
            "# TYPE aerotether_http_connections gauge\naerotether_http_connections %d\n"
            "# HELP aerotether_http_connections_cut_total Connections closed for a slow "
            "request.\n# TYPE aerotether_http_connections_cut_total counter\n"
            "aerotether_http_connections_cut_total{reason=\"headers_deadline\"} %llu\n"
            "aerotether_http_connections_cut_total{reason=\"body_deadline\"} %llu\n"
            "aerotether_http_connections_cut_total{reason=\"headroom\"} %llu\n",
            g->http_connections, g->http_dropped[0], g->http_dropped[1], g->http_dropped[2]);
  pthread_mutex_lock(&m->mu);
  sb_printf(&b,
            "# HELP aerotether_render_requests_total PNG requests by outcome.\n"
            "# TYPE aerotether_render_requests_total counter\n"
            "aerotether_render_requests_total{result=\"hit\"} %llu\n"
            "aerotether_render_requests_total{result=\"rendered\"} %llu\n"
            "aerotether_render_requests_total{result=\"refused\"} %llu\n",
            m->render_hits, m->render_misses, m->render_refused);
  sb_printf(&b, "# HELP aerotether_render_seconds Wall time of renders (CSV read, scene, GL, "
                "PNG).\n# TYPE aerotether_render_seconds histogram\n");
  for (size_t i = 0; i < N_RBUCKETS; i++)
    sb_printf(&b, "aerotether_render_seconds_bucket{le=\"%g\"} %llu\n", render_buckets[i],
              m->render_bucket[i]);
  sb_printf(&b, "aerotether_render_seconds_bucket{le=\"+Inf\"} %llu\n", m->render_misses);
  sb_printf(&b, "aerotether_render_seconds_sum %.6f\naerotether_render_seconds_count %llu\n",
            m->render_sum, m->render_misses);
  sb_printf(&b, "# HELP aerotether_runs_finished_total Runs that left the running state.\n"
                "# TYPE aerotether_runs_finished_total counter\n");
  for (int k = RUN_SUCCEEDED; k < RUN_STATE_COUNT; k++)
    sb_printf(&b, "aerotether_runs_finished_total{state=\"%s\"} %llu\n", run_state_names[k],
              m->runs_finished[k]);
  sb_printf(&b, "# HELP aerotether_run_seconds Wall time of finished runs.\n"
                "# TYPE aerotether_run_seconds histogram\n");
  for (size_t i = 0; i < N_BUCKETS; i++)
    sb_printf(&b, "aerotether_run_seconds_bucket{le=\"%g\"} %llu\n", run_buckets[i],
              m->run_bucket[i]);
  sb_printf(&b, "aerotether_run_seconds_bucket{le=\"+Inf\"} %llu\n", m->run_count);
  sb_printf(&b, "aerotether_run_seconds_sum %.6f\naerotether_run_seconds_count %llu\n", m->run_sum,
            m->run_count);
  sb_printf(&b, "# HELP aerotether_http_requests_total HTTP responses by route and status.\n"
                "# TYPE aerotether_http_requests_total counter\n");
  for (int i = 0; i < m->n_http; i++)
    sb_printf(&b, "aerotether_http_requests_total{method=\"%s\",route=\"%s\",code=\"%d\"} %llu\n",
              m->http[i].method, m->http[i].route, m->http[i].code, m->http[i].n);
  sb_printf(&b, "# HELP aerotether_http_request_duration_seconds Time from a request's "
                "headers to its response being queued (streams: to their first byte), by "
                "route.\n# TYPE aerotether_http_request_duration_seconds histogram\n");
  for (int i = 0; i < m->n_dur; i++) {
    const duration_series *d = &m->dur[i];
    for (size_t k = 0; k < N_HBUCKETS; k++)
      sb_printf(&b,
                "aerotether_http_request_duration_seconds_bucket{route=\"%s\",le=\"%g\"} %llu\n",
                d->route, http_buckets[k], d->bucket[k]);
    sb_printf(&b,
              "aerotether_http_request_duration_seconds_bucket{route=\"%s\",le=\"+Inf\"} %llu\n",
              d->route, d->n);
    sb_printf(&b, "aerotether_http_request_duration_seconds_sum{route=\"%s\"} %.6f\n", d->route,
              d->sum);
    sb_printf(&b, "aerotether_http_request_duration_seconds_count{route=\"%s\"} %llu\n", d->route,
              d->n);
  }
  sb_printf(&b, "# HELP aerotether_http_problems_total Error responses by problem type.\n"
                "# TYPE aerotether_http_problems_total counter\n");
  for (int i = 0; i < m->n_problem; i++)
    sb_printf(&b, "aerotether_http_problems_total{type=\"%s\"} %llu\n", m->problem[i].slug,
              m->problem[i].n);
  pthread_mutex_unlock(&m->mu);
  if (len) *len = b.len;
  return b.p;
}
