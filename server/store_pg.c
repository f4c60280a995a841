/* server/store_pg.c - the shared store: PostgreSQL through libpq.
 *
 * DESIGN
 * Several replicas of the service share one database: runs, their events, their
 * trajectories (compressed chunks, server/traj_db.c) and the queue. Every operation is one
 * SQL statement (data-modifying CTEs where a state change and its event go together), so
 * each is atomic in autocommit and a crash of a replica never leaves half a transition.
 *
 * Connections: a small pool (PG_POOL connections, opened lazily); a thread takes one for
 * one statement. A connection that broke is reopened on its next use, at most once per
 * backoff interval (0.1 s doubling to 5 s), so a database outage costs each call one failed
 * attempt (STORE_EIO) rather than a hang; reads are retried once on a fresh connection.
 *
 * The queue: a claim is "UPDATE ... FROM (SELECT ... WHERE state = 'queued' ORDER BY
 * priority, seq LIMIT 1 FOR UPDATE SKIP LOCKED)": concurrent claimers never wait for each
 * other and never get the same run. A claim sets the lease (owner, expiry) and increments
 * lease_token; the worker's writes (events, progress, the final transition, trajectory
 * chunks) carry the token and are conditional on it, so a worker presumed dead (its lease
 * expired, the run re-queued and claimed by another) can no longer write: STORE_FENCED.
 *
 * Event ids: runs.ev_seq is incremented by the statement that inserts an event (the row
 * lock serialises writers of one run), so a run's event ids are 1, 2, ... without gaps or
 * duplicates whichever replica writes them.
 *
 * Schema: versioned migrations (schema_migrations(version, applied)), applied at open
 * under an advisory lock, so replicas starting together migrate once.
 */
#include <libpq-fe.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "server/log.h"
#include "server/store.h"

#define PG_POOL 8

typedef struct pg_conn {
  PGconn *c;
  int busy;
  double next_try; /* monotonic time before which a broken connection is not retried (s) */
  double backoff;  /* current retry interval (s) */
} pg_conn;

typedef struct pg_store {
  store base;
  char url[1024];
  pthread_mutex_t mu;
  pthread_cond_t cv;
  pg_conn conns[PG_POOL];
} pg_store;

static pg_store *P(store *s) {
  return (pg_store *)s;
}

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static PGconn *connect_url(const char *url) {
  const char *keys[] = {"dbname", "connect_timeout", "application_name", NULL};
  const char *vals[] = {url, "3", "aerotether", NULL};
  PGconn *c = PQconnectdbParams(keys, vals, 1);
  if (c && PQstatus(c) == CONNECTION_OK) {
    PGresult *r = PQexec(c, "SET client_min_messages = warning");
    PQclear(r);
  }
  return c;
}

/* Takes a connection (waits for a free one); NULL when the database cannot be reached. */
static pg_conn *acquire(pg_store *s) {
  pthread_mutex_lock(&s->mu);
  pg_conn *pc = NULL;
  for (;;) {
    for (int i = 0; i < PG_POOL && !pc; i++)
      if (!s->conns[i].busy && s->conns[i].c && PQstatus(s->conns[i].c) == CONNECTION_OK)
        pc = &s->conns[i];
    for (int i = 0; i < PG_POOL && !pc; i++)
      if (!s->conns[i].busy) pc = &s->conns[i];
    if (pc) break;
    pthread_cond_wait(&s->cv, &s->mu);
  }
  pc->busy = 1;
  pthread_mutex_unlock(&s->mu);
  if (pc->c && PQstatus(pc->c) == CONNECTION_OK) return pc;
  double now = mono();
  if (now < pc->next_try) goto down;
  if (pc->c) PQfinish(pc->c);
  pc->c = connect_url(s->url);
  if (PQstatus(pc->c) == CONNECTION_OK) {
    if (pc->backoff > 0) SRV_LOG(INFO, "store: reconnected to PostgreSQL");
    pc->backoff = 0;
    return pc;
  }
  pc->backoff = pc->backoff > 0 ? (pc->backoff * 2 > 5 ? 5 : pc->backoff * 2) : 0.1;
  pc->next_try = now + pc->backoff;
  SRV_LOG(WARN, "store: cannot connect to PostgreSQL (retry in %.1f s): %s", pc->backoff,
          PQerrorMessage(pc->c));
down:
  pthread_mutex_lock(&s->mu);
  pc->busy = 0;
  pthread_cond_signal(&s->cv);
  pthread_mutex_unlock(&s->mu);
  return NULL;
}

static void release(pg_store *s, pg_conn *pc) {
  pthread_mutex_lock(&s->mu);
  pc->busy = 0;
  pthread_cond_signal(&s->cv);
  pthread_mutex_unlock(&s->mu);
}

enum { Q_READ = 1 }; /* retried once on a fresh connection when the connection broke */

/* Runs one statement with text parameters (lens: NULL, or byte lengths with binary formats
 * where fmts[i] = 1). Returns the result (PGRES_TUPLES_OK / COMMAND_OK) or NULL (logged;
 * *sqlstate gets the error's SQLSTATE when given). */
static PGresult *run_sql(pg_store *s, int flags, const char *sql, int n, const char *const *vals,
                         const int *lens, const int *fmts, char sqlstate[6]) {
  if (sqlstate) sqlstate[0] = 0;
  for (int attempt = 0; attempt < 2; attempt++) {
    pg_conn *pc = acquire(s);
    if (!pc) return NULL;
    PGresult *r = PQexecParams(pc->c, sql, n, NULL, vals, lens, fmts, 0);
    ExecStatusType st = PQresultStatus(r);
    if (st == PGRES_TUPLES_OK || st == PGRES_COMMAND_OK) {
      release(s, pc);
      return r;
    }
    const char *code = PQresultErrorField(r, PG_DIAG_SQLSTATE);
    if (sqlstate && code) snprintf(sqlstate, 6, "%s", code);
    int broken = PQstatus(pc->c) != CONNECTION_OK;
    if (!(code && strcmp(code, "23505") == 0)) /* a duplicate key is an answer, not a fault */
      SRV_LOG(ERROR, "store: %.60s...: %s", sql, PQerrorMessage(pc->c));
    PQclear(r);
    release(s, pc);
    if (!(broken && (flags & Q_READ))) return NULL;
  }
  return NULL;
}

static PGresult *q(pg_store *s, int flags, const char *sql, int n, const char *const *vals) {
  return run_sql(s, flags, sql, n, vals, NULL, NULL, NULL);
}

static void fmt_d(char *b, size_t len, double v) {
  snprintf(b, len, "%.17g", v);
}

static char *dup_val(const PGresult *r, int row, int col) {
  if (PQgetisnull(r, row, col)) return NULL;
  return strdup(PQgetvalue(r, row, col));
}

static void copy_val(const PGresult *r, int row, int col, char *dst, size_t cap) {
  snprintf(dst, cap, "%s", PQgetisnull(r, row, col) ? "" : PQgetvalue(r, row, col));
}

static double dbl(const PGresult *r, int row, int col) {
  return PQgetisnull(r, row, col) ? 0 : strtod(PQgetvalue(r, row, col), NULL);
}

static long long lng(const PGresult *r, int row, int col) {
  return PQgetisnull(r, row, col) ? 0 : strtoll(PQgetvalue(r, row, col), NULL, 10);
}

/* ---- schema ------------------------------------------------------------------------ */

static const char *const migrations[] = {
    /* 1: runs and their events */
    "CREATE TABLE runs("
    " seq BIGSERIAL PRIMARY KEY, id TEXT NOT NULL UNIQUE, state TEXT NOT NULL,"
    " name TEXT NOT NULL DEFAULT '', hash TEXT NOT NULL DEFAULT '', idem_key TEXT UNIQUE,"
    " created DOUBLE PRECISION NOT NULL DEFAULT 0, started DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " finished DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " fraction DOUBLE PRECISION NOT NULL DEFAULT 0, sim_t DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " attempts INTEGER NOT NULL DEFAULT 0, cancel_requested INTEGER NOT NULL DEFAULT 0,"
    " scenario TEXT NOT NULL, result TEXT, error TEXT, ev_seq BIGINT NOT NULL DEFAULT 0);"
    "CREATE INDEX runs_state ON runs(state, seq);"
    "CREATE TABLE events("
    " run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE, seq BIGINT NOT NULL,"
    " type TEXT NOT NULL, data TEXT NOT NULL, created DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " PRIMARY KEY(run_id, seq));",
    /* 2: the shared queue (priority, lease, fencing token, replica) and trajectory chunks */
    "ALTER TABLE runs ADD COLUMN priority INTEGER NOT NULL DEFAULT 1,"
    " ADD COLUMN replica TEXT NOT NULL DEFAULT '', ADD COLUMN lease_owner TEXT,"
    " ADD COLUMN lease_token BIGINT NOT NULL DEFAULT 0,"
    " ADD COLUMN lease_expires DOUBLE PRECISION NOT NULL DEFAULT 0;"
    "CREATE INDEX runs_claim ON runs(priority, seq) WHERE state = 'queued';"
    "CREATE INDEX runs_lease ON runs(lease_expires) WHERE state = 'running';"
    "CREATE TABLE traj_chunks("
    " run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE, idx INTEGER NOT NULL,"
    " t0 DOUBLE PRECISION NOT NULL, t1 DOUBLE PRECISION NOT NULL, raw_len BIGINT NOT NULL,"
    " data BYTEA NOT NULL, PRIMARY KEY(run_id, idx));",
    /* 3: batches (issue 17) */
    "CREATE TABLE batches("
    " seq BIGSERIAL PRIMARY KEY, id TEXT NOT NULL UNIQUE, state TEXT NOT NULL,"
    " name TEXT NOT NULL DEFAULT '', kind TEXT NOT NULL DEFAULT '',"
    " created DOUBLE PRECISION NOT NULL DEFAULT 0, finished DOUBLE PRECISION NOT NULL DEFAULT 0,"
    " n_runs INTEGER NOT NULL DEFAULT 0, definition TEXT NOT NULL);"
    "CREATE INDEX batches_state ON batches(state, seq);"
    "CREATE TABLE batch_runs("
    " batch_id TEXT NOT NULL, idx INTEGER NOT NULL, run_id TEXT NOT NULL, state TEXT NOT NULL,"
    " wall DOUBLE PRECISION NOT NULL DEFAULT 0, metrics TEXT, PRIMARY KEY(batch_id, idx));",
    /* 4: the feeder lease of a batch (one replica feeds it; another adopts it when the
     * lease runs out) */
    "ALTER TABLE batches ADD COLUMN feeder TEXT,"
    " ADD COLUMN feeder_until DOUBLE PRECISION NOT NULL DEFAULT 0;",
    /* 5: a run's labels (a JSON object as text) and note (issue 19; SQLite's migration 3) */
    "ALTER TABLE runs ADD COLUMN labels TEXT, ADD COLUMN note TEXT;",
};
#define N_MIGRATIONS ((int)(sizeof migrations / sizeof migrations[0]))

/* Applies the missing migrations in one transaction under an advisory lock. */
static int migrate(PGconn *c, char *err, size_t errlen) {
  PGresult *r = PQexec(c, "BEGIN; SELECT pg_advisory_xact_lock(7291846);"
                          "CREATE TABLE IF NOT EXISTS schema_migrations("
                          " version INTEGER PRIMARY KEY, applied DOUBLE PRECISION NOT NULL);");
  int ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  int have = 0;
  if (ok) {
    r = PQexec(c, "SELECT COALESCE(MAX(version), 0) FROM schema_migrations");
    ok = PQresultStatus(r) == PGRES_TUPLES_OK;
    if (ok) have = atoi(PQgetvalue(r, 0, 0));
    PQclear(r);
  }
  for (int v = have + 1; ok && v <= N_MIGRATIONS; v++) {
    r = PQexec(c, migrations[v - 1]);
    ok = PQresultStatus(r) == PGRES_COMMAND_OK;
    PQclear(r);
    char sql[160];
    snprintf(sql, sizeof sql, "INSERT INTO schema_migrations VALUES(%d, extract(epoch from now()))",
             v);
    if (ok) {
      r = PQexec(c, sql);
      ok = PQresultStatus(r) == PGRES_COMMAND_OK;
      PQclear(r);
    }
    if (ok) SRV_LOG(INFO, "store: PostgreSQL schema migrated to version %d", v);
  }
  if (!ok) snprintf(err, errlen, "migrating the schema failed: %s", PQerrorMessage(c));
  r = PQexec(c, ok ? "COMMIT" : "ROLLBACK");
  PQclear(r);
  if (ok && have > N_MIGRATIONS) {
    snprintf(err, errlen,
             "the database's schema (version %d) is newer than this build's (%d): upgrade "
             "the service",
             have, N_MIGRATIONS);
    return -1;
  }
  return ok ? 0 : -1;
}

static int pg_open(const char *location, store **out, char *err, size_t errlen) {
  *out = NULL;
  pg_store *s = calloc(1, sizeof *s);
  if (!s) {
    snprintf(err, errlen, "out of memory");
    return STORE_EIO;
  }
  s->base.type = &store_pg_type;
  snprintf(s->url, sizeof s->url, "%s", location);
  pthread_mutex_init(&s->mu, NULL);
  pthread_cond_init(&s->cv, NULL);
  PGconn *c = connect_url(s->url);
  if (PQstatus(c) != CONNECTION_OK) {
    /* libpq's message may hold the password given in the URL: it names host and port only */
    snprintf(err, errlen, "cannot connect to PostgreSQL: %s", PQerrorMessage(c));
    PQfinish(c);
    store_pg_type.close(&s->base);
    return STORE_EIO;
  }
  if (migrate(c, err, errlen) != 0) {
    PQfinish(c);
    store_pg_type.close(&s->base);
    return STORE_EIO;
  }
  s->conns[0].c = c;
  *out = &s->base;
  return STORE_OK;
}

static void pg_close(store *base) {
  pg_store *s = P(base);
  for (int i = 0; i < PG_POOL; i++)
    if (s->conns[i].c) PQfinish(s->conns[i].c);
  pthread_cond_destroy(&s->cv);
  pthread_mutex_destroy(&s->mu);
  free(s);
}

/* ---- runs -------------------------------------------------------------------------- */

#define RUN_COLS                                                                                   \
  "seq, id, state, name, hash, COALESCE(idem_key, ''), created, started, finished, fraction, "     \
  "sim_t, attempts, cancel_requested, error, priority, replica, lease_token, lease_expires, "      \
  "labels, note"
#define RUN_NCOLS 20

static void read_run(const PGresult *r, int row, store_run *o, int full) {
  memset(o, 0, sizeof *o);
  o->seq = lng(r, row, 0);
  copy_val(r, row, 1, o->id, sizeof o->id);
  int k = run_state_from_name(PQgetvalue(r, row, 2));
  o->state = k < 0 ? RUN_FAILED : (run_state)k;
  copy_val(r, row, 3, o->name, sizeof o->name);
  copy_val(r, row, 4, o->hash, sizeof o->hash);
  copy_val(r, row, 5, o->idem_key, sizeof o->idem_key);
  o->created_s = dbl(r, row, 6);
  o->started_s = dbl(r, row, 7);
  o->finished_s = dbl(r, row, 8);
  o->fraction = dbl(r, row, 9);
  o->sim_t_s = dbl(r, row, 10);
  o->attempts = (int)lng(r, row, 11);
  o->cancel_requested = (int)lng(r, row, 12);
  o->error = dup_val(r, row, 13);
  o->priority = (int)lng(r, row, 14);
  copy_val(r, row, 15, o->replica, sizeof o->replica);
  o->lease_token = lng(r, row, 16);
  o->lease_expires_s = dbl(r, row, 17);
  o->labels = dup_val(r, row, 18);
  o->note = dup_val(r, row, 19);
  if (full) {
    o->scenario = dup_val(r, row, RUN_NCOLS);
    o->result = dup_val(r, row, RUN_NCOLS + 1);
  }
}

static int pg_insert(store *base, const store_run *r, const char *ev_type, const char *ev_data) {
  pg_store *s = P(base);
  char created[32], prio[16], now[32];
  fmt_d(created, sizeof created, r->created_s);
  snprintf(prio, sizeof prio, "%d", r->priority);
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  fmt_d(now, sizeof now, (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec);
  const char *v[] = {r->id,
                     run_state_names[r->state],
                     r->name,
                     r->hash,
                     r->idem_key[0] ? r->idem_key : NULL,
                     created,
                     r->scenario ? r->scenario : "",
                     prio,
                     ev_type,
                     ev_type ? (ev_data ? ev_data : "{}") : NULL,
                     now,
                     r->labels && strcmp(r->labels, "{}") != 0 ? r->labels : NULL,
                     r->note && r->note[0] ? r->note : NULL};
  char code[6];
  PGresult *res = run_sql(
      s, 0,
      "WITH r AS (INSERT INTO runs(id, state, name, hash, idem_key, created, scenario, priority,"
      "  ev_seq, labels, note) VALUES($1, $2, $3, $4, $5, $6, $7, $8, CASE WHEN $9::text IS NULL"
      "  THEN 0 ELSE 1 END, $12, $13) RETURNING id)"
      " INSERT INTO events(run_id, seq, type, data, created)"
      "  SELECT id, 1, $9, $10, $11 FROM r WHERE $9::text IS NOT NULL",
      13, v, NULL, NULL, code);
  if (!res) return strcmp(code, "23505") == 0 ? STORE_CONFLICT : STORE_EIO;
  PQclear(res);
  return STORE_OK;
}

static int get_where(pg_store *s, const char *where, const char *key, int full, store_run *out) {
  char sql[512];
  snprintf(sql, sizeof sql, "SELECT " RUN_COLS "%s FROM runs WHERE %s",
           full ? ", scenario, result" : "", where);
  const char *v[] = {key};
  PGresult *r = q(s, Q_READ, sql, 1, v);
  if (!r) return STORE_EIO;
  int rc = STORE_NOTFOUND;
  if (PQntuples(r) > 0) {
    read_run(r, 0, out, full);
    rc = STORE_OK;
  }
  PQclear(r);
  return rc;
}

static int pg_get(store *base, const char *id, int full, store_run *out) {
  return get_where(P(base), "id = $1", id, full, out);
}

static int pg_find_idem(store *base, const char *key, store_run *out) {
  return get_where(P(base), "idem_key = $1", key, 0, out);
}

/* "'queued','running'" for a state mask; "" when empty. */
static void state_list(unsigned mask, char *in, size_t cap) {
  size_t len = 0;
  in[0] = 0;
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    if (mask & (1u << k))
      len += (size_t)snprintf(in + len, cap - len, "%s'%s'", len ? "," : "", run_state_names[k]);
}

static int pg_list(store *base, unsigned state_mask, long long before, int max, store_run *out,
                   int *n, int *more) {
  pg_store *s = P(base);
  *n = 0;
  *more = 0;
  char in[128];
  state_list(state_mask, in, sizeof in);
  if (!in[0]) return STORE_OK;
  char sql[512], b[32], lim[16];
  snprintf(sql, sizeof sql,
           "SELECT " RUN_COLS " FROM runs WHERE state IN (%s) AND ($1::bigint <= 0 OR seq < $1)"
           " ORDER BY seq DESC LIMIT $2",
           in);
  snprintf(b, sizeof b, "%lld", before);
  snprintf(lim, sizeof lim, "%d", max + 1);
  const char *v[] = {b, lim};
  PGresult *r = q(s, Q_READ, sql, 2, v);
  if (!r) return STORE_EIO;
  int rows = PQntuples(r);
  for (int i = 0; i < rows; i++) {
    if (*n == max) {
      *more = 1;
      break;
    }
    read_run(r, i, &out[(*n)++], 0);
  }
  PQclear(r);
  return STORE_OK;
}

static int pg_transition_fenced(store *base, const char *id, run_state from, run_state to,
                                double now_s, const char *result, const char *error,
                                const char *ev_type, const char *ev_data, long long token) {
  pg_store *s = P(base);
  char now[32], tok[32];
  fmt_d(now, sizeof now, now_s);
  snprintf(tok, sizeof tok, "%lld", token);
  const char *v[] = {run_state_names[to],
                     now,
                     result,
                     error,
                     id,
                     run_state_names[from],
                     ev_type,
                     ev_type ? (ev_data ? ev_data : "{}") : NULL,
                     tok};
  /* $9: 0 = no lease condition, > 0 = the lease token must be it, -1 = the lease must have
   * expired (then the token is bumped: the old owner's writes are fenced from now on) */
  PGresult *r = q(s, 0,
                  "WITH u AS (UPDATE runs SET state = $1,"
                  "  attempts = attempts + (CASE WHEN $1 = 'running' THEN 1 ELSE 0 END),"
                  "  started = CASE WHEN $1 = 'running' THEN $2::float8 ELSE started END,"
                  "  finished = CASE WHEN $1 IN ('succeeded','failed','cancelled')"
                  "    THEN $2::float8 ELSE finished END,"
                  "  fraction = CASE WHEN $1 IN ('queued','running') THEN 0"
                  "    WHEN $1 = 'succeeded' THEN 1 ELSE fraction END,"
                  "  result = COALESCE($3, result), error = COALESCE($4, error),"
                  "  lease_token = lease_token + CASE WHEN $9::bigint < 0 THEN 1 ELSE 0 END,"
                  "  lease_owner = CASE WHEN $1 = 'running' THEN lease_owner ELSE NULL END,"
                  "  ev_seq = ev_seq + CASE WHEN $7::text IS NULL THEN 0 ELSE 1 END"
                  "  WHERE id = $5 AND state = $6 AND ($9::bigint = 0"
                  "   OR ($9::bigint > 0 AND lease_token = $9::bigint)"
                  "   OR ($9::bigint < 0 AND lease_expires < $2::float8))"
                  "  RETURNING id, ev_seq),"
                  " e AS (INSERT INTO events(run_id, seq, type, data, created)"
                  "  SELECT id, ev_seq, $7, $8, $2::float8 FROM u WHERE $7::text IS NOT NULL)"
                  " SELECT (SELECT count(*) FROM u),"
                  "  (SELECT state FROM runs WHERE id = $5),"
                  "  (SELECT lease_token FROM runs WHERE id = $5)",
                  9, v);
  if (!r) return STORE_EIO;
  int rc = STORE_OK;
  if (lng(r, 0, 0) == 0) {
    if (PQgetisnull(r, 0, 1))
      rc = STORE_NOTFOUND;
    else if (token > 0 && strcmp(PQgetvalue(r, 0, 1), "running") == 0 && lng(r, 0, 2) != token)
      rc = STORE_FENCED;
    else if (token > 0 && from == RUN_RUNNING)
      rc = STORE_FENCED; /* no longer running: someone else ended or re-queued it */
    else
      rc = STORE_CONFLICT;
  }
  PQclear(r);
  return rc;
}

static int pg_transition(store *base, const char *id, run_state from, run_state to, double now_s,
                         const char *result, const char *error, const char *ev_type,
                         const char *ev_data) {
  return pg_transition_fenced(base, id, from, to, now_s, result, error, ev_type, ev_data, 0);
}

/* One statement for an UPDATE of one run by id: OK, or NOTFOUND when no row changed. */
static int update_run(pg_store *s, const char *sql, int n, const char *const *v) {
  PGresult *r = q(s, 0, sql, n, v);
  if (!r) return STORE_EIO;
  int rc = atoi(PQcmdTuples(r)) > 0 ? STORE_OK : STORE_NOTFOUND;
  PQclear(r);
  return rc;
}

static int pg_set_progress(store *base, const char *id, double fraction, double sim_t_s) {
  char f[32], t[32];
  fmt_d(f, sizeof f, fraction);
  fmt_d(t, sizeof t, sim_t_s);
  const char *v[] = {id, f, t};
  return update_run(P(base), "UPDATE runs SET fraction = $2, sim_t = $3 WHERE id = $1", 3, v);
}

/* Labels and note, compare-and-set on the stored labels (store.h). */
static int pg_set_meta(store *base, const char *id, const char *old_labels, const char *labels,
                       const char *note) {
  pg_store *s = P(base);
  const char *v[] = {id, labels && strcmp(labels, "{}") != 0 ? labels : NULL, note, old_labels};
  PGresult *r = q(s, 0,
                  "UPDATE runs SET labels = $2,"
                  " note = CASE WHEN $3::text IS NULL THEN note WHEN $3 = '' THEN NULL ELSE $3 END"
                  " WHERE id = $1 AND COALESCE(labels, '{}') = COALESCE($4, '{}') RETURNING 1",
                  4, v);
  if (!r) return STORE_EIO;
  int n = PQntuples(r);
  PQclear(r);
  if (n > 0) return STORE_OK;
  const char *w[] = {id};
  r = q(s, Q_READ, "SELECT 1 FROM runs WHERE id = $1", 1, w);
  if (!r) return STORE_EIO;
  n = PQntuples(r);
  PQclear(r);
  return n > 0 ? STORE_CONFLICT : STORE_NOTFOUND;
}

static int pg_set_cancel_requested(store *base, const char *id) {
  const char *v[] = {id};
  return update_run(P(base), "UPDATE runs SET cancel_requested = 1 WHERE id = $1", 1, v);
}

static double now_unix(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int pg_append_event_fenced(store *base, const char *id, const char *type, const char *data,
                                  long long token, long long *seq) {
  pg_store *s = P(base);
  char now[32], tok[32];
  fmt_d(now, sizeof now, now_unix());
  snprintf(tok, sizeof tok, "%lld", token);
  const char *v[] = {id, type, data ? data : "{}", now, tok};
  PGresult *r = q(s, 0,
                  "WITH u AS (UPDATE runs SET ev_seq = ev_seq + 1 WHERE id = $1"
                  "  AND ($5::bigint = 0 OR (lease_token = $5::bigint AND state = 'running'))"
                  "  RETURNING ev_seq)"
                  " INSERT INTO events(run_id, seq, type, data, created)"
                  "  SELECT $1, ev_seq, $2, $3, $4::float8 FROM u RETURNING seq",
                  5, v);
  if (!r) return STORE_EIO;
  int rc = STORE_OK;
  if (PQntuples(r) == 0) {
    rc = token ? STORE_FENCED : STORE_NOTFOUND;
  } else if (seq) {
    *seq = lng(r, 0, 0);
  }
  PQclear(r);
  return rc;
}

static int pg_append_event(store *base, const char *id, const char *type, const char *data,
                           long long *seq) {
  return pg_append_event_fenced(base, id, type, data, 0, seq);
}

static int pg_events(store *base, const char *id, long long after, int max, store_event *out,
                     int *n) {
  pg_store *s = P(base);
  *n = 0;
  char a[32], m[16];
  snprintf(a, sizeof a, "%lld", after);
  snprintf(m, sizeof m, "%d", max);
  const char *v[] = {id, a, m};
  PGresult *r = q(s, Q_READ,
                  "SELECT seq, type, data FROM events WHERE run_id = $1 AND seq > $2"
                  " ORDER BY seq LIMIT $3",
                  3, v);
  if (!r) return STORE_EIO;
  int rows = PQntuples(r);
  for (int i = 0; i < rows && *n < max; i++) {
    store_event *e = &out[(*n)++];
    e->seq = lng(r, i, 0);
    copy_val(r, i, 1, e->type, sizeof e->type);
    e->data = dup_val(r, i, 2);
  }
  PQclear(r);
  return STORE_OK;
}

static int pg_count(store *base, long counts[RUN_STATE_COUNT]) {
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    counts[k] = 0;
  PGresult *r = q(P(base), Q_READ, "SELECT state, COUNT(*) FROM runs GROUP BY state", 0, NULL);
  if (!r) return STORE_EIO;
  for (int i = 0; i < PQntuples(r); i++) {
    int k = run_state_from_name(PQgetvalue(r, i, 0));
    if (k >= 0) counts[k] = (long)lng(r, i, 1);
  }
  PQclear(r);
  return STORE_OK;
}

/* Fills ids from column 0 of up to max rows. */
static int read_ids(PGresult *r, char (*ids)[STORE_ID_LEN], int max, int *n) {
  if (!r) return STORE_EIO;
  for (int i = 0; i < PQntuples(r) && *n < max; i++)
    copy_val(r, i, 0, ids[(*n)++], STORE_ID_LEN);
  PQclear(r);
  return STORE_OK;
}

static int pg_ids_in_state(store *base, run_state state, char (*ids)[STORE_ID_LEN], int max,
                           int *n) {
  *n = 0;
  char m[16];
  snprintf(m, sizeof m, "%d", max);
  const char *v[] = {run_state_names[state], m};
  return read_ids(
      q(P(base), Q_READ, "SELECT id FROM runs WHERE state = $1 ORDER BY seq LIMIT $2", 2, v), ids,
      max, n);
}

static int pg_purge(store *base, double before_s, char (*ids)[STORE_ID_LEN], int max, int *n) {
  *n = 0;
  char b[32];
  fmt_d(b, sizeof b, before_s);
  const char *v[] = {b};
  PGresult *r = q(P(base), 0,
                  "DELETE FROM runs WHERE state IN ('succeeded','failed','cancelled')"
                  " AND finished < $1 RETURNING id",
                  1, v);
  if (!r) return STORE_EIO;
  int rows = PQntuples(r);
  for (int i = 0; i < rows && i < max; i++)
    copy_val(r, i, 0, ids[i], STORE_ID_LEN);
  *n = rows;
  PQclear(r);
  return STORE_OK;
}

/* ---- the shared queue ---------------------------------------------------------------- */

static int pg_claim(store *base, const char *replica, const char *owner, double now_s,
                    double lease_s, store_run *out) {
  char now[32], until[32];
  fmt_d(now, sizeof now, now_s);
  fmt_d(until, sizeof until, now_s + lease_s);
  const char *v[] = {owner, now, replica, until};
  PGresult *r = q(P(base), 0,
                  "WITH c AS (SELECT seq AS cseq FROM runs WHERE state = 'queued'"
                  "  ORDER BY priority, seq LIMIT 1 FOR UPDATE SKIP LOCKED)"
                  " UPDATE runs SET state = 'running', attempts = attempts + 1,"
                  "  started = $2::float8, fraction = 0, lease_owner = $1, replica = $3,"
                  "  lease_token = lease_token + 1, lease_expires = $4::float8"
                  " FROM c WHERE seq = c.cseq RETURNING " RUN_COLS ", scenario, result",
                  4, v);
  if (!r) return STORE_EIO;
  int rc = STORE_NOTFOUND;
  if (PQntuples(r) > 0) {
    read_run(r, 0, out, 1);
    rc = STORE_OK;
  }
  PQclear(r);
  return rc;
}

static int pg_renew(store *base, const char *id, long long token, double now_s, double lease_s,
                    double fraction, double sim_t_s, int *cancel) {
  char tok[32], until[32], f[32], t[32];
  snprintf(tok, sizeof tok, "%lld", token);
  fmt_d(until, sizeof until, now_s + lease_s);
  fmt_d(f, sizeof f, fraction);
  fmt_d(t, sizeof t, sim_t_s);
  const char *v[] = {id, tok, until, f, t};
  PGresult *r = q(P(base), 0,
                  "UPDATE runs SET lease_expires = $3::float8,"
                  "  fraction = CASE WHEN $4::float8 >= 0 THEN $4::float8 ELSE fraction END,"
                  "  sim_t = CASE WHEN $4::float8 >= 0 THEN $5::float8 ELSE sim_t END"
                  " WHERE id = $1 AND lease_token = $2 AND state = 'running'"
                  " RETURNING cancel_requested",
                  5, v);
  if (!r) return STORE_EIO;
  int rc = STORE_FENCED;
  if (PQntuples(r) > 0) {
    rc = STORE_OK;
    if (cancel) *cancel = (int)lng(r, 0, 0);
  }
  PQclear(r);
  return rc;
}

static int pg_expired(store *base, double now_s, char (*ids)[STORE_ID_LEN], int max, int *n) {
  char now[32], m[16];
  fmt_d(now, sizeof now, now_s);
  snprintf(m, sizeof m, "%d", max);
  const char *v[] = {now, m};
  return read_ids(q(P(base), Q_READ,
                    "SELECT id FROM runs WHERE state = 'running' AND lease_expires < $1::float8"
                    " ORDER BY seq LIMIT $2",
                    2, v),
                  ids, max, n);
}

static int pg_chunk_put(store *base, const char *id, long long token, int idx, double t0_s,
                        double t1_s, long raw_len, const void *data, size_t len) {
  char tok[32], ix[16], a[32], b[32], raw[32];
  snprintf(tok, sizeof tok, "%lld", token);
  snprintf(ix, sizeof ix, "%d", idx);
  fmt_d(a, sizeof a, t0_s);
  fmt_d(b, sizeof b, t1_s);
  snprintf(raw, sizeof raw, "%ld", raw_len);
  const char *v[] = {id, tok, ix, a, b, raw, data};
  int lens[] = {0, 0, 0, 0, 0, 0, (int)len};
  int fmts[] = {0, 0, 0, 0, 0, 0, 1};
  PGresult *r = run_sql(P(base), 0,
                        "INSERT INTO traj_chunks(run_id, idx, t0, t1, raw_len, data)"
                        " SELECT $1, $3::int, $4::float8, $5::float8, $6::bigint, $7::bytea"
                        " FROM runs WHERE id = $1 AND lease_token = $2::bigint"
                        "  AND state = 'running'"
                        " ON CONFLICT (run_id, idx) DO UPDATE SET t0 = EXCLUDED.t0,"
                        "  t1 = EXCLUDED.t1, raw_len = EXCLUDED.raw_len, data = EXCLUDED.data",
                        7, v, lens, fmts, NULL);
  if (!r) return STORE_EIO;
  int rc = atoi(PQcmdTuples(r)) > 0 ? STORE_OK : STORE_FENCED;
  PQclear(r);
  return rc;
}

static int pg_chunk_clear(store *base, const char *id, long long token) {
  char tok[32];
  snprintf(tok, sizeof tok, "%lld", token);
  const char *v[] = {id, tok};
  PGresult *r = q(P(base), 0,
                  "WITH ok AS (SELECT 1 FROM runs WHERE id = $1 AND lease_token = $2::bigint"
                  "  AND state = 'running'),"
                  " d AS (DELETE FROM traj_chunks WHERE run_id = $1 AND EXISTS(SELECT 1 FROM ok))"
                  " SELECT count(*) FROM ok",
                  2, v);
  if (!r) return STORE_EIO;
  int rc = lng(r, 0, 0) > 0 ? STORE_OK : STORE_FENCED;
  PQclear(r);
  return rc;
}

static int pg_chunks(store *base, const char *id, int from, int max, store_chunk *out, int *n) {
  char f[16], m[16];
  snprintf(f, sizeof f, "%d", from);
  snprintf(m, sizeof m, "%d", max);
  const char *v[] = {id, f, m};
  PGresult *r = q(P(base), Q_READ,
                  "SELECT idx, t0, t1, raw_len, data FROM traj_chunks WHERE run_id = $1"
                  " AND idx >= $2::int ORDER BY idx LIMIT $3",
                  3, v);
  if (!r) return STORE_EIO;
  int rc = STORE_OK;
  for (int i = 0; i < PQntuples(r) && *n < max; i++) {
    store_chunk *c = &out[*n];
    memset(c, 0, sizeof *c);
    c->idx = (int)lng(r, i, 0);
    c->t0_s = dbl(r, i, 1);
    c->t1_s = dbl(r, i, 2);
    c->raw_len = (long)lng(r, i, 3);
    size_t len = 0;
    unsigned char *b = PQunescapeBytea((const unsigned char *)PQgetvalue(r, i, 4), &len);
    if (!b) {
      rc = STORE_EIO;
      break;
    }
    c->data = malloc(len ? len : 1);
    if (!c->data) {
      PQfreemem(b);
      rc = STORE_EIO;
      break;
    }
    memcpy(c->data, b, len);
    c->len = len;
    PQfreemem(b);
    (*n)++;
  }
  PQclear(r);
  if (rc != STORE_OK) {
    store_chunks_clear(out, *n);
    *n = 0;
  }
  return rc;
}

/* ---- batches ----------------------------------------------------------------------- */

#define BATCH_COLS "id, seq, state, name, kind, created, finished, n_runs"

static void read_batch(const PGresult *r, int row, store_batch *b, int full) {
  memset(b, 0, sizeof *b);
  copy_val(r, row, 0, b->id, sizeof b->id);
  b->seq = lng(r, row, 1);
  int k = run_state_from_name(PQgetvalue(r, row, 2));
  b->state = k < 0 ? RUN_FAILED : (run_state)k;
  copy_val(r, row, 3, b->name, sizeof b->name);
  copy_val(r, row, 4, b->kind, sizeof b->kind);
  b->created_s = dbl(r, row, 5);
  b->finished_s = dbl(r, row, 6);
  b->n_runs = (int)lng(r, row, 7);
  if (full) b->definition = dup_val(r, row, 8);
}

static int pg_batch_insert(store *base, const store_batch *b) {
  char created[32], n[16];
  fmt_d(created, sizeof created, b->created_s);
  snprintf(n, sizeof n, "%d", b->n_runs);
  const char *v[] = {b->id, run_state_names[b->state],         b->name, b->kind, created,
                     n,     b->definition ? b->definition : ""};
  char code[6];
  PGresult *r = run_sql(P(base), 0,
                        "INSERT INTO batches(id, state, name, kind, created, n_runs, definition)"
                        " VALUES($1, $2, $3, $4, $5, $6, $7)",
                        7, v, NULL, NULL, code);
  if (!r) return strcmp(code, "23505") == 0 ? STORE_CONFLICT : STORE_EIO;
  PQclear(r);
  return STORE_OK;
}

static int pg_batch_get(store *base, const char *id, int full, store_batch *out) {
  const char *v[] = {id};
  PGresult *r = q(P(base), Q_READ,
                  full ? "SELECT " BATCH_COLS ", definition FROM batches WHERE id = $1"
                       : "SELECT " BATCH_COLS " FROM batches WHERE id = $1",
                  1, v);
  if (!r) return STORE_EIO;
  int rc = STORE_NOTFOUND;
  if (PQntuples(r) > 0) {
    read_batch(r, 0, out, full);
    rc = STORE_OK;
  }
  PQclear(r);
  return rc;
}

static int pg_batch_list(store *base, long long before, int max, store_batch *out, int *n,
                         int *more) {
  *n = 0;
  *more = 0;
  char b[32], lim[16];
  snprintf(b, sizeof b, "%lld", before);
  snprintf(lim, sizeof lim, "%d", max + 1);
  const char *v[] = {b, lim};
  PGresult *r = q(P(base), Q_READ,
                  "SELECT " BATCH_COLS " FROM batches WHERE ($1::bigint <= 0 OR seq < $1)"
                  " ORDER BY seq DESC LIMIT $2",
                  2, v);
  if (!r) return STORE_EIO;
  for (int i = 0; i < PQntuples(r); i++) {
    if (*n == max) {
      *more = 1;
      break;
    }
    read_batch(r, i, &out[(*n)++], 0);
  }
  PQclear(r);
  return STORE_OK;
}

static int pg_batch_set_state(store *base, const char *id, run_state st, double now_s) {
  char f[32];
  fmt_d(f, sizeof f, run_state_terminal(st) ? now_s : 0.0);
  const char *v[] = {id, run_state_names[st], f};
  return update_run(P(base), "UPDATE batches SET state = $2, finished = $3 WHERE id = $1", 3, v);
}

static int pg_batch_ids_in_state(store *base, run_state st, char (*ids)[STORE_ID_LEN], int max,
                                 int *n) {
  *n = 0;
  char m[16];
  snprintf(m, sizeof m, "%d", max);
  const char *v[] = {run_state_names[st], m};
  return read_ids(
      q(P(base), Q_READ, "SELECT id FROM batches WHERE state = $1 ORDER BY seq LIMIT $2", 2, v),
      ids, max, n);
}

static int pg_batch_run_put(store *base, const char *id, const store_batch_run *br) {
  char idx[16], wall[32];
  snprintf(idx, sizeof idx, "%d", br->idx);
  fmt_d(wall, sizeof wall, br->wall_s);
  const char *v[] = {id, idx, br->run_id, run_state_names[br->state], wall, br->metrics};
  PGresult *r = q(P(base), 0,
                  "INSERT INTO batch_runs(batch_id, idx, run_id, state, wall, metrics)"
                  " VALUES($1, $2, $3, $4, $5, $6) ON CONFLICT (batch_id, idx) DO UPDATE SET"
                  " run_id = EXCLUDED.run_id, state = EXCLUDED.state, wall = EXCLUDED.wall,"
                  " metrics = EXCLUDED.metrics",
                  6, v);
  if (!r) return STORE_EIO;
  PQclear(r);
  return STORE_OK;
}

static int pg_batch_runs(store *base, const char *id, store_batch_run **out, int *n) {
  *out = NULL;
  *n = 0;
  const char *v[] = {id};
  PGresult *r = q(P(base), Q_READ,
                  "SELECT idx, run_id, state, wall, metrics FROM batch_runs WHERE batch_id = $1"
                  " ORDER BY idx",
                  1, v);
  if (!r) return STORE_EIO;
  int rows = PQntuples(r);
  if (rows > 0) {
    *out = calloc((size_t)rows, sizeof **out);
    if (!*out) {
      PQclear(r);
      return STORE_EIO;
    }
  }
  for (int i = 0; i < rows; i++) {
    store_batch_run *b = &(*out)[i];
    b->idx = (int)lng(r, i, 0);
    copy_val(r, i, 1, b->run_id, sizeof b->run_id);
    int k = run_state_from_name(PQgetvalue(r, i, 2));
    b->state = k < 0 ? RUN_FAILED : (run_state)k;
    b->wall_s = dbl(r, i, 3);
    b->metrics = dup_val(r, i, 4);
  }
  *n = rows;
  PQclear(r);
  return STORE_OK;
}

static int pg_batch_lease(store *base, const char *id, const char *owner, double now_s,
                          double lease_s, run_state *state) {
  char now[32], until[32];
  fmt_d(now, sizeof now, now_s);
  fmt_d(until, sizeof until, now_s + lease_s);
  const char *v[] = {id, owner, now, until};
  PGresult *r = q(P(base), 0,
                  "WITH u AS (UPDATE batches SET feeder = $2, feeder_until = $4::float8"
                  "  WHERE id = $1 AND (feeder IS NULL OR feeder = $2 OR feeder_until < $3::float8)"
                  "  RETURNING state)"
                  " SELECT (SELECT count(*) FROM u), (SELECT state FROM batches WHERE id = $1)",
                  4, v);
  if (!r) return STORE_EIO;
  int rc = PQgetisnull(r, 0, 1) ? STORE_NOTFOUND : lng(r, 0, 0) > 0 ? STORE_OK : STORE_CONFLICT;
  if (rc != STORE_NOTFOUND && state) {
    int k = run_state_from_name(PQgetvalue(r, 0, 1));
    *state = k < 0 ? RUN_FAILED : (run_state)k;
  }
  PQclear(r);
  return rc;
}

static int pg_ping(store *base) {
  PGresult *r = q(P(base), 0, "SELECT 1", 0, NULL);
  if (!r) return -1;
  PQclear(r);
  return 0;
}

const store_type store_pg_type = {
    .name = "postgres",
    .open = pg_open,
    .close = pg_close,
    .insert = pg_insert,
    .get = pg_get,
    .find_idem = pg_find_idem,
    .list = pg_list,
    .transition = pg_transition,
    .set_progress = pg_set_progress,
    .set_cancel_requested = pg_set_cancel_requested,
    .append_event = pg_append_event,
    .events = pg_events,
    .count = pg_count,
    .ids_in_state = pg_ids_in_state,
    .purge = pg_purge,
    .claim = pg_claim,
    .transition_fenced = pg_transition_fenced,
    .append_event_fenced = pg_append_event_fenced,
    .renew = pg_renew,
    .expired = pg_expired,
    .chunk_put = pg_chunk_put,
    .chunk_clear = pg_chunk_clear,
    .chunks = pg_chunks,
    .ping = pg_ping,
    .batch_insert = pg_batch_insert,
    .batch_get = pg_batch_get,
    .batch_list = pg_batch_list,
    .batch_set_state = pg_batch_set_state,
    .batch_ids_in_state = pg_batch_ids_in_state,
    .batch_run_put = pg_batch_run_put,
    .batch_runs = pg_batch_runs,
    .batch_lease = pg_batch_lease,
    .set_meta = pg_set_meta,
};
