/* server/batch.c - the batch manager and its feeder thread (see server/batch.h). */
#include "server/batch.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/file.h"
#include "server/http.h"
#include "server/log.h"

#define MAX_ACTIVE 256 /* running batches loaded at start */

typedef struct active {
  char id[STORE_ID_LEN];
  api_batch *def;
  api_batch_result *res; /* def->n_runs */
  cJSON **metrics;       /* def->n_runs */
  char *submitted;       /* 1 when run i has a row (def->n_runs) */
  int next;              /* next run index to submit */
  int inflight;          /* submitted, not ended */
  int cancelled;
  struct active *nextp;
} active;

struct batch_mgr {
  batch_mgr_config cfg;
  char *examples_dir;
  store *st;
  jobs *jobs;
  pthread_mutex_t mu;
  pthread_cond_t cv;
  pthread_t th;
  int started, stop;
  active *list;
  int rr; /* round-robin start */
  void (*listener)(void *);
  void *listener_user;
  double last_notify; /* feeder only */
  int shared;         /* a shared store: batches are leased to one replica's feeder */
  double last_share;  /* feeder only */
};

void batch_run_id(const char *batch_id, int idx, char out[STORE_ID_LEN]) {
  snprintf(out, STORE_ID_LEN, "%.24s%08x", batch_id, (unsigned)idx);
}

static int new_id(char id[STORE_ID_LEN]) {
  unsigned char b[16];
  FILE *f = fopen("/dev/urandom", "rb");
  if (!f) return -1;
  size_t n = fread(b, 1, sizeof b, f);
  fclose(f);
  if (n != sizeof b) return -1;
  for (int i = 0; i < 16; i++)
    snprintf(id + 2 * i, 3, "%02x", b[i]);
  return 0;
}

static void active_free(active *a) {
  if (!a) return;
  if (a->def && a->metrics)
    for (int i = 0; i < a->def->n_runs; i++)
      cJSON_Delete(a->metrics[i]);
  free(a->metrics);
  free(a->res);
  free(a->submitted);
  api_batch_free(a->def);
  free(a);
}

static api_batch_state from_run_state(run_state s) {
  switch (s) {
  case RUN_QUEUED:
    return API_BATCH_PENDING;
  case RUN_RUNNING:
    return API_BATCH_RUNNING;
  case RUN_SUCCEEDED:
    return API_BATCH_SUCCEEDED;
  case RUN_CANCELLED:
    return API_BATCH_CANCELLED;
  default:
    return API_BATCH_FAILED;
  }
}

/* The metrics object of a run's summary text: {name: number} for every metric found. */
static cJSON *extract_metrics(const api_batch *b, const char *result) {
  cJSON *sum = result ? cJSON_Parse(result) : NULL;
  cJSON *o = cJSON_CreateObject();
  for (int k = 0; o && sum && k < b->n_metrics; k++) {
    double v;
    if (!api_batch_metric(sum, b->metrics[k], &v)) cJSON_AddNumberToObject(o, b->metrics[k], v);
  }
  cJSON_Delete(sum);
  return o;
}

/* Builds the in-memory state of a stored batch from its rows. */
static active *load_active(batch_mgr *m, const char *id) {
  store_batch row;
  if (store_batch_get(m->st, id, 1, &row) != STORE_OK) return NULL;
  api_errors *errs = calloc(1, sizeof *errs);
  active *a = calloc(1, sizeof *a);
  int ok = errs && a && row.definition &&
           api_batch_parse_ex(row.definition, strlen(row.definition), m->examples_dir,
                              API_BATCH_MAX_LIMIT, 0, &a->def, errs) == 0;
  free(errs);
  store_batch_clear(&row);
  if (!ok) {
    SRV_LOG(ERROR, "batch %s: the stored definition no longer parses", id);
    free(a);
    return NULL;
  }
  snprintf(a->id, sizeof a->id, "%s", id);
  int n = a->def->n_runs;
  a->res = calloc((size_t)n, sizeof *a->res);
  a->metrics = calloc((size_t)n, sizeof *a->metrics);
  a->submitted = calloc((size_t)n, 1);
  store_batch_run *rows = NULL;
  int nr = 0;
  if (!a->res || !a->metrics || !a->submitted ||
      store_batch_runs(m->st, id, &rows, &nr) != STORE_OK) {
    active_free(a);
    return NULL;
  }
  for (int i = 0; i < nr; i++) {
    int k = rows[i].idx;
    if (k < 0 || k >= n) continue;
    a->submitted[k] = 1;
    snprintf(a->res[k].run_id, sizeof a->res[k].run_id, "%s", rows[i].run_id);
    a->res[k].state = from_run_state(rows[i].state);
    a->res[k].wall_s = rows[i].wall_s;
    if (rows[i].metrics) a->metrics[k] = cJSON_Parse(rows[i].metrics);
    a->res[k].summary = a->metrics[k];
    if (!run_state_terminal(rows[i].state)) a->inflight++;
    if (k + 1 > a->next) a->next = k + 1;
  }
  store_batch_runs_free(rows, nr);
  return a;
}

/* Records run k's final state and metrics. */
static void finish_run(batch_mgr *m, active *a, int k, const store_run *r) {
  store_run full;
  memset(&full, 0, sizeof full);
  cJSON *mobj = NULL;
  if (r->state == RUN_SUCCEEDED && store_get(m->st, r->id, 1, &full) == STORE_OK)
    mobj = extract_metrics(a->def, full.result);
  store_run_clear(&full);
  double wall = r->finished_s > r->started_s && r->started_s > 0 ? r->finished_s - r->started_s : 0;
  char *text = mobj ? api_batch_print(mobj, 0) : NULL; /* exact */
  store_batch_run row = {.idx = k, .state = r->state, .wall_s = wall, .metrics = text};
  snprintf(row.run_id, sizeof row.run_id, "%.32s", r->id);
  store_batch_run_put(m->st, a->id, &row);
  free(text);
  cJSON_Delete(a->metrics[k]);
  a->metrics[k] = mobj;
  a->res[k].summary = mobj;
  a->res[k].state = from_run_state(r->state);
  a->res[k].wall_s = wall;
  a->inflight--;
}

/* Submits run k; 1 submitted (or found), 0 queue full / stopping, -1 failed. */
static int submit_run(batch_mgr *m, active *a, const api_batch_plan_info *plan, int k) {
  unsigned long long seed = 0;
  cJSON *doc = api_batch_scenario(a->def, plan, k, &seed);
  char *text = doc ? cJSON_PrintUnformatted(doc) : NULL;
  cJSON_Delete(doc);
  if (!text) return -1;
  store_run r;
  memset(&r, 0, sizeof r);
  batch_run_id(a->id, k, r.id);
  snprintf(r.name, sizeof r.name, "%.80s #%d", a->def->name, k);
  http_hash(text, strlen(text), r.hash);
  r.state = RUN_QUEUED;
  r.created_s = jobs_now();
  r.scenario = text;
  char labels[96]; /* GET /v1/runs?label=batch:<id> lists the batch's runs */
  snprintf(labels, sizeof labels, "{\"batch\":\"%.32s\"}", a->id);
  r.labels = labels;
  /* below interactive runs; the feeder bounds its own in-flight count */
  int rc = jobs_submit_at(m->jobs, &r, POOL_PRIO_BATCH, JOBS_UNBOUNDED);
  r.labels = NULL;
  free(text);
  if (rc == JOBS_FULL || rc == JOBS_STOPPING) return 0;
  if (rc != STORE_OK && rc != STORE_CONFLICT) return -1;
  /* STORE_CONFLICT: inserted before a crash, not yet recorded here: record it now */
  store_batch_run row = {.idx = k, .state = RUN_QUEUED};
  snprintf(row.run_id, sizeof row.run_id, "%.32s", r.id);
  if (store_batch_run_put(m->st, a->id, &row) != STORE_OK) return -1;
  snprintf(a->res[k].run_id, sizeof a->res[k].run_id, "%s", r.id);
  a->res[k].state = API_BATCH_PENDING;
  a->submitted[k] = 1;
  a->inflight++;
  return 1;
}

static int total_inflight(batch_mgr *m) {
  int n = 0;
  for (active *a = m->list; a; a = a->nextp)
    n += a->inflight;
  return n;
}

/* One batch's step: collect ended runs, plan, submit. Returns 1 if anything changed; sets
 * *done when the batch has ended. */
static int step(batch_mgr *m, active *a, int *budget, int *done) {
  int changed = 0;
  *done = 0;
  for (int k = 0; k < a->next; k++) {
    if (!a->submitted[k] || a->res[k].state >= API_BATCH_SUCCEEDED) continue;
    store_run r;
    int rc = store_get(m->st, a->res[k].run_id, 0, &r);
    if (rc == STORE_NOTFOUND) { /* purged: count it failed */
      memset(&r, 0, sizeof r);
      snprintf(r.id, sizeof r.id, "%.32s", a->res[k].run_id);
      r.state = RUN_FAILED;
      rc = STORE_OK;
    }
    if (rc != STORE_OK) continue;
    if (run_state_terminal(r.state)) {
      finish_run(m, a, k, &r);
      changed = 1;
    } else if (from_run_state(r.state) != a->res[k].state) {
      a->res[k].state = from_run_state(r.state);
      changed = 1;
    }
    store_run_clear(&r);
  }
  if (a->cancelled) {
    *done = a->inflight == 0;
    return changed;
  }
  api_batch_plan_info plan;
  if (api_batch_plan(a->def, a->res, a->def->n_runs, &plan)) return changed;
  while (*budget > 0 && a->next < plan.planned) {
    int rc = submit_run(m, a, &plan, a->next);
    if (rc <= 0) {
      if (rc < 0) SRV_LOG(ERROR, "batch %s: cannot submit run %d", a->id, a->next);
      *budget = 0;
      break;
    }
    a->next++;
    (*budget)--;
    changed = 1;
  }
  *done = plan.finished && a->next >= plan.planned && a->inflight == 0;
  api_batch_plan_clear(&plan);
  return changed;
}

/* Shared store: every second, renew the feeder leases of this replica's batches (a batch
 * another replica took over is dropped here; a cancel asked through another replica is
 * carried out here), then adopt the running batches nobody feeds (their replica died or
 * stopped: their lease ran out). Called by the feeder thread only. */
static void share_batches(batch_mgr *m) {
  double now = jobs_now();
  if (now - m->last_share < 1.0) return;
  m->last_share = now;
  const char *owner = jobs_lease_owner(m->jobs);
  double lease = jobs_lease_s(m->jobs);
  pthread_mutex_lock(&m->mu);
  for (active **pp = &m->list; *pp;) {
    active *a = *pp;
    run_state st = RUN_RUNNING;
    int rc = store_batch_lease(m->st, a->id, owner, now, lease, &st);
    if (rc == STORE_CONFLICT || rc == STORE_NOTFOUND) {
      SRV_LOG(WARN, "batch %s: fed by another replica now; dropped here", a->id);
      *pp = a->nextp;
      active_free(a);
      continue;
    }
    if (rc == STORE_OK && st == RUN_CANCELLED && !a->cancelled) {
      a->cancelled = 1; /* cancelled through another replica */
      for (int k = 0; k < a->next; k++) {
        if (!a->submitted[k] || a->res[k].state >= API_BATCH_SUCCEEDED) continue;
        run_state rs;
        jobs_cancel(m->jobs, a->res[k].run_id, &rs);
      }
    }
    pp = &a->nextp;
  }
  pthread_mutex_unlock(&m->mu);
  char(*ids)[STORE_ID_LEN] = malloc(MAX_ACTIVE * sizeof *ids);
  int n = 0;
  if (ids && store_batch_ids_in_state(m->st, RUN_RUNNING, ids, MAX_ACTIVE, &n) == STORE_OK) {
    for (int i = 0; i < n; i++) {
      pthread_mutex_lock(&m->mu);
      active *a = m->list;
      while (a && strcmp(a->id, ids[i]) != 0)
        a = a->nextp;
      pthread_mutex_unlock(&m->mu);
      run_state st = RUN_FAILED;
      if (a || store_batch_lease(m->st, ids[i], owner, now, lease, &st) != STORE_OK ||
          st != RUN_RUNNING)
        continue;
      a = load_active(m, ids[i]);
      if (!a) continue;
      SRV_LOG(WARN, "batch %s: adopted (its feeder's lease ran out)", ids[i]);
      pthread_mutex_lock(&m->mu);
      active **pp = &m->list;
      while (*pp)
        pp = &(*pp)->nextp;
      *pp = a;
      pthread_mutex_unlock(&m->mu);
    }
  }
  free(ids);
}

static void tick(batch_mgr *m) {
  if (m->shared) share_batches(m);
  int changed = 0;
  pthread_mutex_lock(&m->mu);
  int budget = m->cfg.inflight - total_inflight(m);
  int n = 0;
  for (active *a = m->list; a; a = a->nextp)
    n++;
  /* round robin: the batch after last tick's first goes first */
  for (int t = 0; t < n; t++) {
    int want = (m->rr + t) % n, i = 0;
    active *a = m->list;
    while (a && i < want) {
      a = a->nextp;
      i++;
    }
    if (!a) break;
    int done = 0;
    if (step(m, a, &budget, &done)) changed = 1;
    if (done) {
      if (!a->cancelled) store_batch_set_state(m->st, a->id, RUN_SUCCEEDED, jobs_now());
      SRV_LOG(INFO, "batch %s %s", a->id, a->cancelled ? "cancelled" : "finished");
      active **pp = &m->list;
      while (*pp != a)
        pp = &(*pp)->nextp;
      *pp = a->nextp;
      active_free(a);
      n--;
      t--;
      changed = 1;
    }
  }
  m->rr = n ? (m->rr + 1) % n : 0;
  void (*fn)(void *) = m->listener;
  void *user = m->listener_user;
  pthread_mutex_unlock(&m->mu);
  double now = jobs_now();
  if (fn && (changed || now - m->last_notify > 1.0)) {
    m->last_notify = now;
    fn(user);
  }
}

static void *feeder(void *arg) {
  batch_mgr *m = arg;
  pthread_mutex_lock(&m->mu);
  while (!m->stop) {
    pthread_mutex_unlock(&m->mu);
    tick(m);
    pthread_mutex_lock(&m->mu);
    if (m->stop) break;
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    long ns = ts.tv_nsec + (long)(m->cfg.tick_s * 1e9);
    ts.tv_sec += ns / 1000000000L;
    ts.tv_nsec = ns % 1000000000L;
    pthread_cond_timedwait(&m->cv, &m->mu, &ts);
  }
  pthread_mutex_unlock(&m->mu);
  return NULL;
}

batch_mgr *batch_mgr_create(const batch_mgr_config *cfg, store *st, jobs *j, char *err,
                            size_t errlen) {
  batch_mgr *m = calloc(1, sizeof *m);
  if (!m) {
    snprintf(err, errlen, "out of memory");
    return NULL;
  }
  m->cfg = *cfg;
  if (m->cfg.inflight < 1) m->cfg.inflight = 1;
  if (m->cfg.tick_s <= 0) m->cfg.tick_s = 0.05;
  if (m->cfg.max_runs < 1) m->cfg.max_runs = API_BATCH_DEFAULT_LIMIT;
  m->examples_dir = cfg->examples_dir ? strdup(cfg->examples_dir) : NULL;
  m->st = st;
  m->jobs = j;
  pthread_mutex_init(&m->mu, NULL);
  pthread_cond_init(&m->cv, NULL);
  m->shared = store_shared(st);
  char(*ids)[STORE_ID_LEN] = malloc(MAX_ACTIVE * sizeof *ids);
  int n = 0;
  /* shared store: the feeder adopts running batches whose lease is free (share_batches) */
  if (ids && !m->shared &&
      store_batch_ids_in_state(st, RUN_RUNNING, ids, MAX_ACTIVE, &n) == STORE_OK) {
    active **tail = &m->list;
    for (int i = 0; i < n; i++) {
      active *a = load_active(m, ids[i]);
      if (!a) {
        store_batch_set_state(st, ids[i], RUN_FAILED, jobs_now());
        continue;
      }
      *tail = a;
      tail = &a->nextp;
    }
    if (n) SRV_LOG(INFO, "batches: %d running batch(es) resumed", n);
  }
  free(ids);
  if (pthread_create(&m->th, NULL, feeder, m) != 0) {
    snprintf(err, errlen, "cannot start the batch feeder");
    batch_mgr_free(m);
    return NULL;
  }
  m->started = 1;
  return m;
}

void batch_mgr_stop(batch_mgr *m) {
  if (!m || !m->started) return;
  pthread_mutex_lock(&m->mu);
  m->stop = 1;
  pthread_cond_broadcast(&m->cv);
  pthread_mutex_unlock(&m->mu);
  pthread_join(m->th, NULL);
  m->started = 0;
}

void batch_mgr_free(batch_mgr *m) {
  if (!m) return;
  batch_mgr_stop(m);
  while (m->list) {
    active *a = m->list;
    m->list = a->nextp;
    active_free(a);
  }
  pthread_mutex_destroy(&m->mu);
  pthread_cond_destroy(&m->cv);
  free(m->examples_dir);
  free(m);
}

store *batch_mgr_store(batch_mgr *m) {
  return m->st;
}

void batch_mgr_set_listener(batch_mgr *m, void (*fn)(void *), void *user) {
  pthread_mutex_lock(&m->mu);
  m->listener = fn;
  m->listener_user = user;
  pthread_mutex_unlock(&m->mu);
}

/* The definition with an example base copied in (the stored batch stands alone). */
static char *resolve(batch_mgr *m, const char *text, size_t len) {
  cJSON *root = cJSON_ParseWithLength(text, len);
  cJSON *base = cJSON_GetObjectItemCaseSensitive(root, "base");
  cJSON *ex = cJSON_GetObjectItemCaseSensitive(base, "example");
  if (cJSON_IsString(ex) && m->examples_dir) {
    char path[4096];
    snprintf(path, sizeof path, "%s/%s.json", m->examples_dir, ex->valuestring);
    size_t n = 0;
    char *t = api_read_file(path, (size_t)64 << 20, &n);
    cJSON *doc = t ? cJSON_ParseWithLength(t, n) : NULL;
    free(t);
    if (doc) {
      cJSON_DeleteItemFromObjectCaseSensitive(base, "example");
      cJSON_AddItemToObject(base, "scenario", doc);
    }
  }
  char *out = root ? cJSON_PrintUnformatted(root) : NULL;
  cJSON_Delete(root);
  return out;
}

int batch_mgr_submit(batch_mgr *m, const char *text, size_t len, api_errors *errs,
                     store_batch *out) {
  api_batch *b = NULL;
  if (api_batch_parse(text, len, m->examples_dir, m->cfg.max_runs, &b, errs)) return -1;
  memset(out, 0, sizeof *out);
  if (new_id(out->id)) {
    api_batch_free(b);
    return STORE_EIO;
  }
  out->state = RUN_RUNNING;
  snprintf(out->name, sizeof out->name, "%s", b->name);
  snprintf(out->kind, sizeof out->kind, "%s", api_batch_kind_names[b->kind]);
  out->created_s = jobs_now();
  out->n_runs = b->n_runs;
  api_batch_free(b);
  char *def = resolve(m, text, len);
  if (!def) return STORE_EIO;
  out->definition = def;
  int rc = store_batch_insert(m->st, out);
  out->definition = NULL;
  free(def);
  if (rc != STORE_OK) return STORE_EIO;
  if (m->shared) /* this replica feeds it */
    store_batch_lease(m->st, out->id, jobs_lease_owner(m->jobs), jobs_now(), jobs_lease_s(m->jobs),
                      NULL);
  active *a = load_active(m, out->id);
  if (!a) return STORE_EIO;
  pthread_mutex_lock(&m->mu);
  active **pp = &m->list;
  while (*pp)
    pp = &(*pp)->nextp;
  *pp = a;
  pthread_cond_broadcast(&m->cv);
  pthread_mutex_unlock(&m->mu);
  return 0;
}

int batch_mgr_cancel(batch_mgr *m, const char *id, run_state *state) {
  store_batch row;
  int rc = store_batch_get(m->st, id, 0, &row);
  if (rc != STORE_OK) return rc;
  *state = row.state;
  if (run_state_terminal(row.state)) return STORE_CONFLICT;
  pthread_mutex_lock(&m->mu);
  active *a = m->list;
  while (a && strcmp(a->id, id) != 0)
    a = a->nextp;
  if (a && !a->cancelled) {
    a->cancelled = 1;
    store_batch_set_state(m->st, id, RUN_CANCELLED, jobs_now());
    for (int k = 0; k < a->next; k++) {
      if (!a->submitted[k] || a->res[k].state >= API_BATCH_SUCCEEDED) continue;
      run_state st;
      jobs_cancel(m->jobs, a->res[k].run_id, &st);
    }
  } else if (!a) {
    store_batch_set_state(m->st, id, RUN_CANCELLED, jobs_now());
  }
  pthread_cond_broadcast(&m->cv);
  pthread_mutex_unlock(&m->mu);
  *state = RUN_CANCELLED;
  return STORE_OK;
}

int batch_mgr_view(batch_mgr *m, const char *id, batch_view *v) {
  memset(v, 0, sizeof *v);
  int rc = store_batch_get(m->st, id, 1, &v->row);
  if (rc != STORE_OK) return rc;
  api_errors *errs = calloc(1, sizeof *errs);
  int ok = errs && v->row.definition &&
           api_batch_parse_ex(v->row.definition, strlen(v->row.definition), m->examples_dir,
                              API_BATCH_MAX_LIMIT, 0, &v->def, errs) == 0;
  free(errs);
  if (!ok) {
    batch_view_free(v);
    return STORE_EIO;
  }
  int n = v->def->n_runs;
  v->res = calloc((size_t)n, sizeof *v->res);
  v->metrics = calloc((size_t)n, sizeof *v->metrics);
  store_batch_run *rows = NULL;
  int nr = 0;
  if (!v->res || !v->metrics || store_batch_runs(m->st, id, &rows, &nr) != STORE_OK) {
    batch_view_free(v);
    return STORE_EIO;
  }
  int last = -1;
  for (int i = 0; i < nr; i++) {
    int k = rows[i].idx;
    if (k < 0 || k >= n) continue;
    snprintf(v->res[k].run_id, sizeof v->res[k].run_id, "%s", rows[i].run_id);
    run_state st = rows[i].state;
    if (!run_state_terminal(st)) { /* the run's own state is fresher */
      store_run r;
      if (store_get(m->st, rows[i].run_id, 0, &r) == STORE_OK) {
        if (!run_state_terminal(r.state)) st = r.state;
        store_run_clear(&r);
      }
    }
    v->res[k].state = from_run_state(st);
    v->res[k].wall_s = rows[i].wall_s;
    if (rows[i].metrics) v->metrics[k] = cJSON_Parse(rows[i].metrics);
    v->res[k].summary = v->metrics[k];
    if (k > last) last = k;
  }
  store_batch_runs_free(rows, nr);
  if (api_batch_plan(v->def, v->res, n, &v->plan)) {
    batch_view_free(v);
    return STORE_EIO;
  }
  v->n = v->plan.planned;
  if (last + 1 > v->n) v->n = last + 1;
  /* runs a cancelled batch never submitted */
  if (v->row.state == RUN_CANCELLED)
    for (int k = 0; k < v->n; k++)
      if (!v->res[k].run_id[0]) v->res[k].state = API_BATCH_CANCELLED;
  api_batch_counts(v->res, v->n, v->counts);
  return STORE_OK;
}

void batch_view_free(batch_view *v) {
  if (v->metrics && v->def)
    for (int i = 0; i < v->def->n_runs; i++)
      cJSON_Delete(v->metrics[i]);
  free(v->metrics);
  free(v->res);
  api_batch_plan_clear(&v->plan);
  api_batch_free(v->def);
  store_batch_clear(&v->row);
  memset(v, 0, sizeof *v);
}

static void iso(cJSON *o, const char *key, double t) {
  if (t <= 0) {
    cJSON_AddNullToObject(o, key);
    return;
  }
  time_t sec = (time_t)floor(t);
  struct tm tm;
  gmtime_r(&sec, &tm);
  char b[48], base[32];
  strftime(base, sizeof base, "%Y-%m-%dT%H:%M:%S", &tm);
  snprintf(b, sizeof b, "%s.%03dZ", base, (int)((t - floor(t)) * 1000.0));
  cJSON_AddStringToObject(o, key, b);
}

cJSON *batch_view_status(const batch_view *v) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "id", v->row.id);
  cJSON_AddStringToObject(o, "name", v->row.name);
  cJSON_AddStringToObject(o, "kind", v->row.kind);
  cJSON_AddStringToObject(o, "status", run_state_names[v->row.state]);
  int done =
      v->counts[API_BATCH_SUCCEEDED] + v->counts[API_BATCH_FAILED] + v->counts[API_BATCH_CANCELLED];
  int total = v->def->kind == API_BATCH_SEARCH && v->plan.finished ? v->n : v->def->n_runs;
  cJSON *r = cJSON_AddObjectToObject(o, "runs");
  cJSON_AddNumberToObject(r, "total", total);
  cJSON_AddNumberToObject(r, "planned", v->n);
  cJSON_AddNumberToObject(r, "done", done);
  cJSON_AddNumberToObject(r, "succeeded", v->counts[API_BATCH_SUCCEEDED]);
  cJSON_AddNumberToObject(r, "failed", v->counts[API_BATCH_FAILED]);
  cJSON_AddNumberToObject(r, "cancelled", v->counts[API_BATCH_CANCELLED]);
  cJSON_AddNumberToObject(r, "running", v->counts[API_BATCH_RUNNING]);
  cJSON_AddNumberToObject(r, "pending", v->counts[API_BATCH_PENDING]);
  cJSON_AddNumberToObject(o, "progress", total > 0 ? (double)done / total : 1.0);
  double now = jobs_now(), el = now - v->row.created_s;
  if (run_state_terminal(v->row.state))
    cJSON_AddNumberToObject(o, "eta_s", 0);
  else if (done > 0 && el > 0)
    cJSON_AddNumberToObject(o, "eta_s", el / done * (total - done));
  else
    cJSON_AddNullToObject(o, "eta_s");
  iso(o, "created_at", v->row.created_s);
  iso(o, "finished_at", v->row.finished_s);
  if (v->def->kind == API_BATCH_SEARCH) {
    cJSON *s = cJSON_AddObjectToObject(o, "search");
    cJSON_AddNumberToObject(s, "candidates", v->plan.n_candidates);
    cJSON_AddBoolToObject(s, "converged", v->plan.converged);
    if (v->plan.best >= 0)
      cJSON_AddNumberToObject(s, "best_objective", v->plan.best_f);
    else
      cJSON_AddNullToObject(s, "best_objective");
  }
  cJSON *l = cJSON_AddObjectToObject(o, "links");
  char b[160];
  static const char *const links[][2] = {{"self", ""},          {"table", "/table"},
                                         {"csv", "/table.csv"}, {"stats", "/stats"},
                                         {"events", "/events"}, {"heatmap", "/heatmap.png"},
                                         {"line", "/line.png"}};
  for (int i = 0; i < 7; i++) {
    snprintf(b, sizeof b, "/v1/batches/%s%s", v->row.id, links[i][1]);
    cJSON_AddStringToObject(l, links[i][0], b);
  }
  return o;
}
