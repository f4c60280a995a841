/* server/render_http.c - render route parameters, PNG cache, render threads (see
 * render_http.h for the design). */
#define _DEFAULT_SOURCE /* DT_REG, utimensat/futimens under -std=c11 */
#include "server/render_http.h"

#include <dirent.h>
#include <errno.h>
#include <stdarg.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "api/provenance.h"
#include "api/trajectory.h"
#include "render/render.h"
#include "server/log.h"
#include "server/query.h"
#include "server/render_run.h"
#include "sim/consts.h"

#define RHTTP_VERSION   "r2" /* bump when the images change for the same input */
#define RHTTP_QUEUE_MAX 32

/* ---- parameters ------------------------------------------------------------------ */

const char rhttp_param_names[] = "t, width, height, azimuth_deg, elevation_deg, distance_m, "
                                 "fov_deg, frames, profile_azimuth_deg, tension_max_N";

static const char *const known[] = {
    "t",          "width",   "height", "azimuth_deg",         "elevation_deg",
    "distance_m", "fov_deg", "frames", "profile_azimuth_deg", "tension_max_N"};

int rhttp_param_known(const char *name) {
  for (size_t i = 0; i < sizeof known / sizeof known[0]; i++)
    if (strcmp(name, known[i]) == 0) return 1;
  return 0;
}

static int num(const char *t, double *out) {
  if (!t || !*t) return -1;
  char *end;
  errno = 0;
  double v = strtod(t, &end);
  if (*end || errno == ERANGE || !isfinite(v)) return -1;
  *out = v;
  return 0;
}

/* A number in [lo, hi] (exclusive bounds when lo_ex/hi_ex); 1 if given, 0 if absent,
 * -1 after adding an error. */
static int range(rhttp_lookup get, void *u, const char *name, double lo, int lo_ex, double hi,
                 const char *unit, double *out, api_errors *errs) {
  const char *v = get(u, name);
  if (!v) return 0;
  double x;
  if (num(v, &x) || (lo_ex ? x <= lo : x < lo) || x > hi) {
    if (hi >= 1e9)
      api_errors_add(errs, name, "must be a number %s %g (%s); got '%.40s'", lo_ex ? ">" : ">=", lo,
                     unit, v);
    else
      api_errors_add(errs, name, "must be a number %s %g and <= %g (%s); got '%.40s'",
                     lo_ex ? ">" : ">=", lo, hi, unit, v);
    return -1;
  }
  *out = x;
  return 1;
}

static int camera_view(int view) {
  return view == RENDER_VIEW_SYSTEM || view == RENDER_VIEW_ATTITUDE;
}

static void only_for(api_errors *errs, const char *name, const char *views) {
  api_errors_add(errs, name, "applies to the %s view%s only", views, strchr(views, ' ') ? "s" : "");
}

int rhttp_parse_params(int view, rhttp_lookup get, void *u, rhttp_params *p, api_errors *errs) {
  memset(p, 0, sizeof *p);
  p->view = view;
  p->width = 1280;
  p->height = 720;
  int n0 = errs->n;
  long w;
  const char *v = get(u, "width");
  if (v && query_long(v, RHTTP_MIN_PX, RHTTP_MAX_PX, &w))
    api_errors_add(errs, "width", "must be an integer %d..%d (pixels); got '%.40s'", RHTTP_MIN_PX,
                   RHTTP_MAX_PX, v);
  else if (v)
    p->width = (int)w;
  v = get(u, "height");
  if (v && query_long(v, RHTTP_MIN_PX, RHTTP_MAX_PX, &w))
    api_errors_add(errs, "height", "must be an integer %d..%d (pixels); got '%.40s'", RHTTP_MIN_PX,
                   RHTTP_MAX_PX, v);
  else if (v)
    p->height = (int)w;
  p->has_t = range(get, u, "t", 0, 0, 1e9, "s", &p->t_s, errs) == 1;
  int cam = 0, rc;
  rc = range(get, u, "azimuth_deg", -360, 0, 360, "deg", &p->azimuth_deg, errs);
  p->has_azimuth = rc == 1;
  cam |= rc != 0 ? 1 : 0;
  rc = range(get, u, "elevation_deg", -85, 0, 89, "deg", &p->elevation_deg, errs);
  p->has_elevation = rc == 1;
  cam |= rc != 0 ? 2 : 0;
  cam |= range(get, u, "distance_m", 0, 1, 1e6, "m", &p->distance_m, errs) != 0 ? 4 : 0;
  cam |= range(get, u, "fov_deg", 5, 0, 120, "deg", &p->fov_deg, errs) != 0 ? 8 : 0;
  if (!camera_view(view)) {
    static const char *const cn[] = {"azimuth_deg", "elevation_deg", "distance_m", "fov_deg"};
    for (int i = 0; i < 4; i++)
      if (cam & (1 << i)) only_for(errs, cn[i], "system and attitude");
  }
  rc = range(get, u, "profile_azimuth_deg", -360, 0, 360, "deg", &p->profile_azimuth_deg, errs);
  p->has_profile_azimuth = rc == 1;
  if (rc != 0 && view != RENDER_VIEW_PROFILE) only_for(errs, "profile_azimuth_deg", "profile");
  range(get, u, "tension_max_N", 0, 1, 1e12, "N", &p->tension_max_N, errs);
  v = get(u, "frames");
  if (v) {
    if (view != RENDER_VIEW_PROFILE) {
      only_for(errs, "frames", "profile");
    } else {
      const char *s = v;
      int bad = !*s;
      while (*s && !bad) {
        char *end;
        errno = 0;
        double x = strtod(s, &end);
        if (end == s || errno == ERANGE || !isfinite(x) || x < 0 || (*end && *end != ',')) {
          bad = 1;
          break;
        }
        if (p->n_frames == RHTTP_FRAMES_MAX) {
          api_errors_add(errs, "frames", "at most %d times", RHTTP_FRAMES_MAX);
          bad = 2;
          break;
        }
        if (p->has_t && x > p->t_s) {
          api_errors_add(errs, "frames", "every frame time must be <= t (%g s); got %g s", p->t_s,
                         x);
          bad = 2;
          break;
        }
        p->frames_s[p->n_frames++] = x;
        s = *end ? end + 1 : end;
        if (*end && !*s) bad = 1; /* trailing comma */
      }
      if (bad == 1)
        api_errors_add(errs, "frames",
                       "must be times >= 0 (s) separated by commas, e.g. 0,30,60; got '%.40s'", v);
    }
  }
  return errs->n > n0 ? -1 : 0;
}

/* ---- hashing, keys ----------------------------------------------------------------- */

static void make_key(rhttp_pool *pool, rhttp_job *j, const char *tkey);

/* ---- the pool ---------------------------------------------------------------------- */

/* A render thread's own state: the pool thread's local slot (pool.h). */
typedef struct rthread {
  render_ctx *ctx; /* created in the thread at its first job, used only there */
  char err[256];
} rthread;

struct rhttp_pool {
  char data_dir[2048];
  char cache_dir[2100];
  size_t cache_max;
  metrics *m;
  task_pool *tp;      /* the server's pool: renders run on its render lane */
  pthread_mutex_t mu; /* cache_bytes, ctx_ok */
  int ctx_ok;         /* threads that created their context */
  size_t cache_bytes;
};

rhttp_job *rhttp_job_new(const char *run_id, const char *scenario, int terminal,
                         const rhttp_params *params) {
  rhttp_job *j = calloc(1, sizeof *j);
  if (!j) return NULL;
  snprintf(j->run_id, sizeof j->run_id, "%s", run_id);
  j->scenario = strdup(scenario ? scenario : "");
  if (!j->scenario) {
    free(j);
    return NULL;
  }
  j->terminal = terminal;
  j->p = *params;
  return j;
}

void rhttp_job_free(rhttp_job *j) {
  if (!j) return;
  free(j->scenario);
  free(j->png);
  free(j);
}

static void set_param_problem(rhttp_job *j, const char *param, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void set_param_problem(rhttp_job *j, const char *param, const char *fmt, ...) {
  outcome_problem(&j->out, 400, "bad-parameter", "Invalid query parameter", "%s", "");
  snprintf(j->param, sizeof j->param, "%s", param);
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(j->message, sizeof j->message, fmt, ap);
  va_end(ap);
}

/* ---- the cache ------------------------------------------------------------------- */

static void make_key(rhttp_pool *pool, rhttp_job *j, const char *tkey) {
  const rhttp_params *p = &j->p;
  char k[1024];
  int n = snprintf(k, sizeof k, "%s|%s|%s|%s|%dx%d|t=%s|az=%d:%.17g|el=%d:%.17g|d=%.17g|fov=%.17g|",
                   RHTTP_VERSION, api_version(), j->run_id, render_view_names[p->view], p->width,
                   p->height, tkey, p->has_azimuth, p->azimuth_deg, p->has_elevation,
                   p->elevation_deg, p->distance_m, p->fov_deg);
  n += snprintf(k + n, sizeof k - (size_t)n, "pa=%d:%.17g|tm=%.17g|fr=", p->has_profile_azimuth,
                p->profile_azimuth_deg, p->tension_max_N);
  for (int i = 0; i < p->n_frames && (size_t)n < sizeof k - 32; i++)
    n += snprintf(k + n, sizeof k - (size_t)n, "%.17g,", p->frames_s[i]);
  char h[API_HASH_LEN];
  api_scenario_hash(k, strlen(k), h); /* SHA-256 of the key: its first 16 hex digits */
  snprintf(j->key_hash, sizeof j->key_hash, "%.16s", h + 7);
  snprintf(j->path, sizeof j->path, "%s/%s-%s.png", pool->cache_dir, j->run_id, j->key_hash);
}

static unsigned char *read_all(const char *path, size_t *len) {
  int fd = open(path, O_RDONLY);
  if (fd < 0) return NULL;
  struct stat sb;
  unsigned char *buf = NULL;
  if (fstat(fd, &sb) == 0 && sb.st_size > 0 && sb.st_size < (1 << 28)) {
    buf = malloc((size_t)sb.st_size);
    size_t got = 0;
    while (buf && got < (size_t)sb.st_size) {
      ssize_t k = read(fd, buf + got, (size_t)sb.st_size - got);
      if (k <= 0) break;
      got += (size_t)k;
    }
    if (buf && got == (size_t)sb.st_size) {
      *len = got;
      futimens(fd, NULL); /* mtime = now: least recently used goes first */
    } else {
      free(buf);
      buf = NULL;
    }
  }
  close(fd);
  return buf;
}

typedef struct centry {
  char name[96];
  time_t mtime;
  size_t size;
} centry;

static int cmp_centry(const void *a, const void *b) {
  const centry *x = a, *y = b;
  if (x->mtime != y->mtime) return x->mtime < y->mtime ? -1 : 1;
  return strcmp(x->name, y->name);
}

/* Scans the cache directory: total bytes; when evict_to is given, deletes the oldest
 * files until the total is <= *evict_to. prefix: delete only (and all) files starting
 * with it. Caller holds the pool mutex. */
static size_t cache_scan(rhttp_pool *pool, const size_t *evict_to, const char *prefix) {
  DIR *d = opendir(pool->cache_dir);
  if (!d) return 0;
  centry *e = NULL;
  size_t n = 0, cap = 0, total = 0;
  struct dirent *de;
  while ((de = readdir(d))) {
    size_t l = strlen(de->d_name);
    if (de->d_name[0] == '.' || l < 5 || l >= sizeof e->name) continue;
    if (prefix && strncmp(de->d_name, prefix, strlen(prefix)) == 0) {
      char path[2300];
      snprintf(path, sizeof path, "%s/%s", pool->cache_dir, de->d_name);
      unlink(path);
      continue;
    }
    int tmp = strcmp(de->d_name + l - 4, ".tmp") == 0;
    if (!tmp && strcmp(de->d_name + l - 4, ".png") != 0) continue;
    char path[2300];
    snprintf(path, sizeof path, "%s/%s", pool->cache_dir, de->d_name);
    struct stat sb;
    if (stat(path, &sb) != 0) continue;
    if (tmp) {
      if (time(NULL) - sb.st_mtime > 600) unlink(path); /* left by a crash */
      continue;
    }
    if (n == cap) {
      cap = cap ? 2 * cap : 256;
      centry *ne = realloc(e, cap * sizeof *e);
      if (!ne) break;
      e = ne;
    }
    snprintf(e[n].name, sizeof e[n].name, "%s", de->d_name);
    e[n].mtime = sb.st_mtime;
    e[n].size = (size_t)sb.st_size;
    total += e[n].size;
    n++;
  }
  closedir(d);
  if (evict_to && total > *evict_to) {
    qsort(e, n, sizeof *e, cmp_centry);
    int gone = 0;
    for (size_t i = 0; i < n && total > *evict_to; i++) {
      char path[2300];
      snprintf(path, sizeof path, "%s/%s", pool->cache_dir, e[i].name);
      if (unlink(path) == 0) {
        snprintf(path, sizeof path, "%s/%s.t", pool->cache_dir, e[i].name);
        unlink(path);
        total -= e[i].size;
        gone++;
      }
    }
    SRV_LOG(DEBUG, "render cache: evicted %d file(s), %zu bytes left", gone, total);
  }
  free(e);
  return total;
}

static void cache_put(rhttp_pool *pool, const rhttp_job *j) {
  if (!pool->cache_max || !j->cacheable || j->len > pool->cache_max / 4) return;
  char tmp[4300];
  snprintf(tmp, sizeof tmp, "%s.%lx.tmp", j->path, (unsigned long)pthread_self());
  FILE *f = fopen(tmp, "wb");
  if (!f) return;
  int ok = fwrite(j->png, 1, j->len, f) == j->len;
  ok &= fclose(f) == 0;
  char tp[4300]; /* the time drawn, for X-Render-T-S on hits; written first */
  snprintf(tp, sizeof tp, "%s.t", j->path);
  FILE *tf = fopen(tp, "w");
  if (tf) {
    fprintf(tf, "%.17g\n", j->t_used_s);
    fclose(tf);
  }
  struct stat old;
  int existed = stat(j->path, &old) == 0;
  if (!ok || rename(tmp, j->path) != 0) {
    unlink(tmp);
    return;
  }
  pthread_mutex_lock(&pool->mu);
  pool->cache_bytes += j->len - (existed ? (size_t)old.st_size : 0);
  if (pool->cache_bytes > pool->cache_max) {
    size_t to = pool->cache_max / 10 * 8;
    pool->cache_bytes = cache_scan(pool, &to, NULL);
  }
  pthread_mutex_unlock(&pool->mu);
}

void rhttp_cache_forget(rhttp_pool *pool, const char *run_id) {
  if (!pool) return;
  char prefix[STORE_ID_LEN + 2];
  snprintf(prefix, sizeof prefix, "%s-", run_id);
  pthread_mutex_lock(&pool->mu);
  pool->cache_bytes = cache_scan(pool, NULL, prefix);
  pthread_mutex_unlock(&pool->mu);
}

/* ---- the trajectory file ----------------------------------------------------------- */

static void csv_path(const rhttp_pool *pool, const char *id, char *out, size_t len) {
  snprintf(out, len, "%s/runs/%s.csv", pool->data_dir, id);
}

/* ---- HTTP-thread side ---------------------------------------------------------------- */

int rhttp_prepare(rhttp_pool *pool, rhttp_job *j, const char *if_none_match) {
  char path[4200];
  csv_path(pool, j->run_id, path, sizeof path);
  double last = 0;
  int rc = api_traj_last_time(path, &last);
  if (rc < 0) {
    outcome_problem(&j->out, 500, "internal", "Internal server error",
                    "cannot read the trajectory file");
    return RHTTP_DONE;
  }
  if (rc == 0) {
    outcome_problem(&j->out, 409, "no-sample", "No sample yet",
                    "the run has no sampled state yet; retry in a moment");
    j->out.retry_after_s = 1;
    return RHTTP_DONE;
  }
  char tkey[64];
  if (j->terminal) {
    if (j->p.has_t) {
      snprintf(tkey, sizeof tkey, "%.17g", j->p.t_s);
      j->has_cutoff = 1;
      j->cutoff_t_s = j->p.t_s;
    } else {
      snprintf(tkey, sizeof tkey, "end");
    }
  } else if (j->p.has_t && j->p.t_s < last) {
    snprintf(tkey, sizeof tkey, "%.17g", j->p.t_s);
    j->has_cutoff = 1;
    j->cutoff_t_s = j->p.t_s;
  } else {
    snprintf(tkey, sizeof tkey, "row:%.17g", last);
    j->has_cutoff = 1;
    j->cutoff_t_s = last;
    j->cutoff_exact = 1;
  }
  make_key(pool, j, tkey);
  j->cacheable = pool->cache_max > 0;
  if (if_none_match) {
    char tag[24];
    snprintf(tag, sizeof tag, "\"%s\"", j->key_hash);
    if (strstr(if_none_match, tag) || strcmp(if_none_match, "*") == 0) {
      j->out.status = 304;
      j->cache_hit = 1;
      return RHTTP_DONE;
    }
  }
  if (j->cacheable) {
    size_t len = 0;
    unsigned char *png = read_all(j->path, &len);
    if (png && len > 8) {
      j->png = png;
      j->len = len;
      j->out.status = 200;
      j->cache_hit = 1;
      j->t_used_s = -1; /* unknown unless the sidecar says */
      char tp[4300];
      snprintf(tp, sizeof tp, "%s.t", j->path);
      FILE *f = fopen(tp, "r");
      if (f) {
        if (fscanf(f, "%lf", &j->t_used_s) != 1) j->t_used_s = -1;
        fclose(f);
      }
      metrics_render_done(pool->m, 1, 0);
      return RHTTP_DONE;
    }
    free(png);
  }
  return RHTTP_RENDER;
}

static void render_task_run(pool_task *t, void **local);

static void render_task_done(pool_task *t) {
  rhttp_job *j = (rhttp_job *)((char *)t - offsetof(rhttp_job, task));
  outcome_done(&j->out); /* the last touch: the connection may free j at once */
}

void rhttp_submit(rhttp_pool *pool, rhttp_job *j) {
  j->owner = pool;
  j->task.lane = POOL_LANE_RENDER;
  j->task.priority = POOL_PRIO_INTERACTIVE;
  j->task.run = render_task_run;
  j->task.done = render_task_done;
  int rc = pool_submit(pool->tp, &j->task, 0);
  if (rc == POOL_OK) return;
  if (rc == POOL_STOPPING) {
    outcome_problem(&j->out, 503, "shutting-down", "Shutting down", "the server is stopping");
  } else {
    pool_lane_stats ls;
    pool_stats(pool->tp, POOL_LANE_RENDER, &ls);
    outcome_problem(&j->out, 503, "render-busy", "Renderer busy",
                    "%d renders are waiting (the limit); retry in a second", ls.queue_max);
  }
  j->out.retry_after_s = rc == POOL_STOPPING ? 5 : 1;
  metrics_render_done(pool->m, -1, 0);
  outcome_done(&j->out);
}

/* ---- render-thread side -------------------------------------------------------------- */

/* Renders j; fills its outcome. The state comes from the run's trajectory file through
 * rrun_recorded (server/render_run.h), as `aerotether render` draws it. */
static void render_job(rhttp_pool *pool, rthread *th, rhttp_job *j) {
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  api_errors *errs = calloc(1, sizeof *errs);
  api_scenario *sc = NULL;
  rrun_drawn drawn;
  memset(&drawn, 0, sizeof drawn);

  if (!th->ctx) {
    outcome_problem(&j->out, 503, "render-unavailable", "Rendering unavailable",
                    "this server cannot render: %s", th->err);
    goto out;
  }
  const char *text = j->scenario;
  if (!errs || api_scenario_parse(text, strlen(text), &sc, errs) != 0) {
    outcome_problem(&j->out, 500, "internal", "Internal server error",
                    "the stored scenario no longer validates");
    goto out;
  }
  char msg[256];
  if (!rrun_view_usable(sc, j->p.view, msg, sizeof msg)) {
    set_param_problem(j, "view", "%s", msg);
    goto out;
  }
  double dur = sc->run.duration_s;
  if (j->p.has_t && j->p.t_s > dur * (1 + 1e-12) + 1e-9) {
    set_param_problem(j, "t", "must be a number >= 0 and <= %g (s), the run's duration; got %g",
                      dur, j->p.t_s);
    goto out;
  }
  for (int i = 0; i < j->p.n_frames; i++)
    if (j->p.frames_s[i] > dur * (1 + 1e-12) + 1e-9) {
      set_param_problem(j, "frames", "every frame time must be <= %g (s), the run's duration", dur);
      goto out;
    }
  char path[4200];
  csv_path(pool, j->run_id, path, sizeof path);
  double cutoff = !j->has_cutoff    ? INFINITY
                  : j->cutoff_exact ? j->cutoff_t_s
                                    : j->cutoff_t_s + rrun_half_sample(sc);
  int rc =
      rrun_recorded(th->ctx, sc, path, &j->p, cutoff, &j->png, &j->len, &drawn, msg, sizeof msg);
  if (rc == RRUN_NO_ROW) {
    outcome_problem(&j->out, 409, "no-sample", "No sample yet", "the run has no sampled state yet");
    j->out.retry_after_s = 1;
    goto out;
  }
  if (rc) {
    outcome_problem(&j->out, 500, "internal", "Internal server error", "render: %s", msg);
    goto out;
  }
  j->out.status = 200;
  j->t_used_s = drawn.t_s;
  cache_put(pool, j);
out:
  clock_gettime(CLOCK_MONOTONIC, &t1);
  j->render_ms = 1e3 * (double)(t1.tv_sec - t0.tv_sec) + 1e-6 * (double)(t1.tv_nsec - t0.tv_nsec);
  if (j->out.status == 200) metrics_render_done(pool->m, 0, j->render_ms * 1e-3);
  rrun_drawn_free(&drawn);
  api_scenario_free(sc);
  free(errs);
}

static void render_task_run(pool_task *t, void **local) {
  rhttp_job *j = (rhttp_job *)((char *)t - offsetof(rhttp_job, task));
  rhttp_pool *pool = j->owner;
  rthread *th = *local;
  if (!th) { /* the thread's first render: its context, then reused for every render */
    th = calloc(1, sizeof *th);
    if (!th) {
      outcome_problem(&j->out, 503, "render-unavailable", "Rendering unavailable", "out of memory");
      return;
    }
    *local = th;
    th->ctx = render_ctx_create(RHTTP_MAX_PX, RHTTP_MAX_PX, th->err, sizeof th->err);
    if (!th->ctx) SRV_LOG(WARN, "render thread: no render context: %s", th->err);
    pthread_mutex_lock(&pool->mu);
    pool->ctx_ok += th->ctx != NULL;
    pthread_mutex_unlock(&pool->mu);
  }
  render_job(pool, th, j);
}

static void render_local_free(void *local) {
  rthread *th = local;
  render_ctx_free(th->ctx);
  free(th);
}

/* pool_shutdown took the job off the queue: it answers 503 and resumes its connection. */
static void render_task_dropped(pool_task *t) {
  rhttp_job *j = (rhttp_job *)((char *)t - offsetof(rhttp_job, task));
  outcome_problem(&j->out, 503, "shutting-down", "Shutting down", "the server is stopping");
  j->out.retry_after_s = 5;
  outcome_done(&j->out);
}

pool_lane_config rhttp_lane_config(int threads) {
  return (pool_lane_config){.threads = threads < 1 ? 1 : threads,
                            .queue_max = RHTTP_QUEUE_MAX,
                            .dropped = render_task_dropped,
                            .local_free = render_local_free,
                            .low_priority = 0};
}

rhttp_pool *rhttp_pool_create(task_pool *tp, const char *data_dir, size_t cache_max_bytes,
                              metrics *m, char *err, size_t errlen) {
  rhttp_pool *p = calloc(1, sizeof *p);
  if (!p) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  snprintf(p->data_dir, sizeof p->data_dir, "%s", data_dir);
  snprintf(p->cache_dir, sizeof p->cache_dir, "%s/render-cache", data_dir);
  p->cache_max = cache_max_bytes;
  p->m = m;
  p->tp = tp;
  pthread_mutex_init(&p->mu, NULL);
  if (p->cache_max) {
    if (mkdir(p->cache_dir, 0755) != 0 && errno != EEXIST) {
      SRV_LOG(WARN, "render cache disabled: cannot create %s: %s", p->cache_dir, strerror(errno));
      p->cache_max = 0;
    } else {
      size_t to = p->cache_max / 10 * 8;
      pthread_mutex_lock(&p->mu);
      p->cache_bytes = cache_scan(p, &to, NULL);
      pthread_mutex_unlock(&p->mu);
    }
  }
  return p;
}

void rhttp_pool_free(rhttp_pool *p) {
  if (!p) return;
  pthread_mutex_destroy(&p->mu);
  free(p);
}

void rhttp_get_stats(rhttp_pool *p, rhttp_stats *out) {
  memset(out, 0, sizeof *out);
  if (!p) return;
  pool_lane_stats ls;
  pool_stats(p->tp, POOL_LANE_RENDER, &ls);
  pthread_mutex_lock(&p->mu);
  out->threads = ls.threads;
  out->threads_ready = p->ctx_ok;
  out->queue_depth = ls.queued;
  out->cache_bytes = p->cache_bytes;
  out->cache_max_bytes = p->cache_max;
  pthread_mutex_unlock(&p->mu);
}
