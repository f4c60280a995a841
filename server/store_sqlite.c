/* server/store_sqlite.c - the embedded store: one SQLite file in WAL mode.
 *
 * DESIGN
 * One connection per store, guarded by one mutex: every operation is a handful of
 * indexed statements (microseconds), so HTTP and worker threads simply take turns.
 * WAL with synchronous=NORMAL: a committed transaction survives a crash of the
 * process (kill -9); a power cut may lose the last few commits. State transitions are
 * "UPDATE ... WHERE id = ? AND state = ?" inside a transaction together with their
 * event, so a run's state and its event log never disagree.
 *
 * Schema (user_version 1):
 *   runs(seq PK autoincrement, id unique, state text, name, hash, idem_key unique,
 *        created, started, finished, fraction, sim_t, attempts, cancel_requested,
 *        scenario, result, error)
 *   events(run_id, seq, type, data, created; PK (run_id, seq))
 *   batches(seq PK autoincrement, id unique, state, name, kind, created, finished, n_runs,
 *           definition)
 *   batch_runs(batch_id, idx, run_id, state, wall, metrics; PK (batch_id, idx))
 * (the batch tables are created on open when missing: older files gain them as they are)
 * Versioned migrations after that base schema (the same table as PostgreSQL's,
 * server/store_pg.c): schema_migrations(version, applied); version 1 is the base schema
 * above (files made before the table existed count as version 1), version 2 adds
 * runs.priority and runs.replica (the shared store's columns; replica stays '' here),
 * version 3 adds runs.labels (a JSON object text, matched with json_extract) and runs.note.
 */
#include <errno.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "server/log.h"
#include "server/store.h"

typedef struct sqlite_store {
  store base;
  sqlite3 *db;
  pthread_mutex_t mu;
} sqlite_store;

static const char schema_sql[] =
    "CREATE TABLE IF NOT EXISTS runs("
    " seq INTEGER PRIMARY KEY AUTOINCREMENT,"
    " id TEXT NOT NULL UNIQUE,"
    " state TEXT NOT NULL,"
    " name TEXT NOT NULL DEFAULT '',"
    " hash TEXT NOT NULL DEFAULT '',"
    " idem_key TEXT UNIQUE,"
    " created REAL NOT NULL DEFAULT 0, started REAL NOT NULL DEFAULT 0,"
    " finished REAL NOT NULL DEFAULT 0,"
    " fraction REAL NOT NULL DEFAULT 0, sim_t REAL NOT NULL DEFAULT 0,"
    " attempts INTEGER NOT NULL DEFAULT 0, cancel_requested INTEGER NOT NULL DEFAULT 0,"
    " scenario TEXT NOT NULL, result TEXT, error TEXT);"
    "CREATE INDEX IF NOT EXISTS runs_state ON runs(state, seq);"
    "CREATE TABLE IF NOT EXISTS events("
    " run_id TEXT NOT NULL, seq INTEGER NOT NULL, type TEXT NOT NULL, data TEXT NOT NULL,"
    " created REAL NOT NULL DEFAULT 0, PRIMARY KEY(run_id, seq)) WITHOUT ROWID;"
    "CREATE TABLE IF NOT EXISTS batches("
    " seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE, state TEXT NOT NULL,"
    " name TEXT NOT NULL DEFAULT '', kind TEXT NOT NULL DEFAULT '',"
    " created REAL NOT NULL DEFAULT 0, finished REAL NOT NULL DEFAULT 0,"
    " n_runs INTEGER NOT NULL DEFAULT 0, definition TEXT NOT NULL);"
    "CREATE INDEX IF NOT EXISTS batches_state ON batches(state, seq);"
    "CREATE TABLE IF NOT EXISTS batch_runs("
    " batch_id TEXT NOT NULL, idx INTEGER NOT NULL, run_id TEXT NOT NULL, state TEXT NOT NULL,"
    " wall REAL NOT NULL DEFAULT 0, metrics TEXT, PRIMARY KEY(batch_id, idx)) WITHOUT ROWID;"
    "PRAGMA user_version = 1;";

/* Migrations after version 1, in order (version = index + 2). */
static const char *const sq_migrations[] = {
    "ALTER TABLE runs ADD COLUMN priority INTEGER NOT NULL DEFAULT 1;"
    "ALTER TABLE runs ADD COLUMN replica TEXT NOT NULL DEFAULT '';",
    "ALTER TABLE runs ADD COLUMN labels TEXT;"
    "ALTER TABLE runs ADD COLUMN note TEXT;",
};

static sqlite_store *S(store *s) {
  return (sqlite_store *)s;
}

static int fail(sqlite_store *s, const char *what) {
  SRV_LOG(ERROR, "store: %s: %s", what, sqlite3_errmsg(s->db));
  return STORE_EIO;
}

static sqlite3_stmt *prep(sqlite_store *s, const char *sql) {
  sqlite3_stmt *st = NULL;
  if (sqlite3_prepare_v2(s->db, sql, -1, &st, NULL) != SQLITE_OK) {
    fail(s, sql);
    return NULL;
  }
  return st;
}

static int exec(sqlite_store *s, const char *sql) {
  char *msg = NULL;
  if (sqlite3_exec(s->db, sql, NULL, NULL, &msg) != SQLITE_OK) {
    SRV_LOG(ERROR, "store: %s: %s", sql, msg ? msg : "?");
    sqlite3_free(msg);
    return STORE_EIO;
  }
  return STORE_OK;
}

static void bind_text(sqlite3_stmt *st, int i, const char *t) {
  if (t)
    sqlite3_bind_text(st, i, t, -1, SQLITE_TRANSIENT);
  else
    sqlite3_bind_null(st, i);
}

static char *col_dup(sqlite3_stmt *st, int i) {
  const unsigned char *t = sqlite3_column_text(st, i);
  if (!t) return NULL;
  size_t n = (size_t)sqlite3_column_bytes(st, i);
  char *c = malloc(n + 1);
  if (c) {
    memcpy(c, t, n);
    c[n] = 0;
  }
  return c;
}

static void col_copy(sqlite3_stmt *st, int i, char *dst, size_t cap) {
  const unsigned char *t = sqlite3_column_text(st, i);
  snprintf(dst, cap, "%s", t ? (const char *)t : "");
}

static double now_unix(void) {
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Records version 1 (the base schema) and applies the later migrations not yet applied, each
 * in a transaction with its row in schema_migrations. */
static int migrate(sqlite_store *s) {
  if (exec(s, "CREATE TABLE IF NOT EXISTS schema_migrations("
              " version INTEGER PRIMARY KEY, applied REAL NOT NULL);"
              "INSERT OR IGNORE INTO schema_migrations VALUES(1, (julianday('now') - 2440587.5) * "
              "86400.0);"))
    return STORE_EIO;
  sqlite3_stmt *st = prep(s, "SELECT MAX(version) FROM schema_migrations");
  if (!st) return STORE_EIO;
  int have = sqlite3_step(st) == SQLITE_ROW ? sqlite3_column_int(st, 0) : 0;
  sqlite3_finalize(st);
  int last = 1 + (int)(sizeof sq_migrations / sizeof sq_migrations[0]);
  for (int v = have + 1; v <= last; v++) {
    char rec[128];
    snprintf(rec, sizeof rec,
             "INSERT INTO schema_migrations VALUES(%d, (julianday('now') - 2440587.5) * 86400.0);",
             v);
    if (exec(s, "BEGIN IMMEDIATE")) return STORE_EIO;
    if (exec(s, sq_migrations[v - 2]) || exec(s, rec) || exec(s, "COMMIT")) {
      exec(s, "ROLLBACK");
      return STORE_EIO;
    }
    SRV_LOG(INFO, "store: SQLite schema migrated to version %d", v);
  }
  return STORE_OK;
}

static int sq_open(const char *location, store **out, char *err, size_t errlen) {
  *out = NULL;
  if (mkdir(location, 0755) != 0 && errno != EEXIST) {
    snprintf(err, errlen, "cannot create data directory '%s': %s", location, strerror(errno));
    return STORE_EIO;
  }
  char path[4096];
  snprintf(path, sizeof path, "%s/aerotether.db", location);
  sqlite_store *s = calloc(1, sizeof *s);
  if (!s) {
    snprintf(err, errlen, "out of memory");
    return STORE_EIO;
  }
  s->base.type = &store_sqlite_type;
  pthread_mutex_init(&s->mu, NULL);
  int rc = sqlite3_open_v2(path, &s->db,
                           SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
  if (rc != SQLITE_OK) {
    snprintf(err, errlen, "cannot open '%s': %s", path, s->db ? sqlite3_errmsg(s->db) : "?");
    sqlite3_close(s->db);
    pthread_mutex_destroy(&s->mu);
    free(s);
    return STORE_EIO;
  }
  sqlite3_busy_timeout(s->db, 5000);
  if (exec(s, "PRAGMA journal_mode=WAL;") || exec(s, "PRAGMA synchronous=NORMAL;") ||
      exec(s, "PRAGMA foreign_keys=ON;") || exec(s, schema_sql) || migrate(s)) {
    snprintf(err, errlen, "cannot initialise '%s': %s", path, sqlite3_errmsg(s->db));
    sqlite3_close(s->db);
    pthread_mutex_destroy(&s->mu);
    free(s);
    return STORE_EIO;
  }
  *out = &s->base;
  return STORE_OK;
}

static void sq_close(store *base) {
  sqlite_store *s = S(base);
  sqlite3_close(s->db);
  pthread_mutex_destroy(&s->mu);
  free(s);
}

/* Appends an event; caller holds the mutex (and usually a transaction). */
static int add_event(sqlite_store *s, const char *id, const char *type, const char *data,
                     long long *seq) {
  sqlite3_stmt *st = prep(s, "INSERT INTO events(run_id, seq, type, data, created)"
                             " SELECT ?1, COALESCE(MAX(seq), 0) + 1, ?2, ?3, ?4 FROM events"
                             " WHERE run_id = ?1 RETURNING seq");
  if (!st) return STORE_EIO;
  sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, type, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 3, data ? data : "{}", -1, SQLITE_TRANSIENT);
  sqlite3_bind_double(st, 4, now_unix());
  int rc = sqlite3_step(st);
  if (rc == SQLITE_ROW && seq) *seq = sqlite3_column_int64(st, 0);
  while (rc == SQLITE_ROW)
    rc = sqlite3_step(st);
  sqlite3_finalize(st);
  return rc == SQLITE_DONE ? STORE_OK : fail(s, "append event");
}

static int sq_insert(store *base, const store_run *r, const char *ev_type, const char *ev_data) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  int out = STORE_EIO;
  if (exec(s, "BEGIN IMMEDIATE")) goto done;
  sqlite3_stmt *st = prep(s, "INSERT INTO runs(id, state, name, hash, idem_key, created, scenario,"
                             " priority, labels, note) VALUES(?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
  if (!st) goto rollback;
  sqlite3_bind_text(st, 1, r->id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 2, run_state_names[r->state], -1, SQLITE_STATIC);
  sqlite3_bind_text(st, 3, r->name, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 4, r->hash, -1, SQLITE_TRANSIENT);
  bind_text(st, 5, r->idem_key[0] ? r->idem_key : NULL);
  sqlite3_bind_double(st, 6, r->created_s);
  bind_text(st, 7, r->scenario ? r->scenario : "");
  sqlite3_bind_int(st, 8, r->priority);
  bind_text(st, 9, r->labels && strcmp(r->labels, "{}") != 0 ? r->labels : NULL);
  bind_text(st, 10, r->note && *r->note ? r->note : NULL);
  int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc == SQLITE_CONSTRAINT) {
    out = STORE_CONFLICT;
    goto rollback;
  }
  if (rc != SQLITE_DONE) {
    fail(s, "insert run");
    goto rollback;
  }
  if (ev_type && add_event(s, r->id, ev_type, ev_data, NULL)) goto rollback;
  out = exec(s, "COMMIT") ? STORE_EIO : STORE_OK;
  if (out == STORE_OK) goto done;
rollback:
  exec(s, "ROLLBACK");
done:
  pthread_mutex_unlock(&s->mu);
  return out;
}

#define RUN_COLS                                                                                   \
  "seq, id, state, name, hash, COALESCE(idem_key, ''), created, started, finished, fraction, "     \
  "sim_t, attempts, cancel_requested, error, labels, note"

static void read_run(sqlite3_stmt *st, store_run *r, int full) {
  memset(r, 0, sizeof *r);
  r->seq = sqlite3_column_int64(st, 0);
  col_copy(st, 1, r->id, sizeof r->id);
  char state[24];
  col_copy(st, 2, state, sizeof state);
  int k = run_state_from_name(state);
  r->state = k < 0 ? RUN_FAILED : (run_state)k;
  col_copy(st, 3, r->name, sizeof r->name);
  col_copy(st, 4, r->hash, sizeof r->hash);
  col_copy(st, 5, r->idem_key, sizeof r->idem_key);
  r->created_s = sqlite3_column_double(st, 6);
  r->started_s = sqlite3_column_double(st, 7);
  r->finished_s = sqlite3_column_double(st, 8);
  r->fraction = sqlite3_column_double(st, 9);
  r->sim_t_s = sqlite3_column_double(st, 10);
  r->attempts = sqlite3_column_int(st, 11);
  r->cancel_requested = sqlite3_column_int(st, 12);
  r->error = col_dup(st, 13);
  r->labels = col_dup(st, 14);
  r->note = col_dup(st, 15);
  if (full) {
    r->scenario = col_dup(st, 16);
    r->result = col_dup(st, 17);
  }
}

static int get_where(sqlite_store *s, const char *where, const char *key, int full,
                     store_run *out) {
  char sql[512];
  snprintf(sql, sizeof sql, "SELECT " RUN_COLS "%s FROM runs WHERE %s",
           full ? ", scenario, result" : "", where);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, sql);
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, key, -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
      read_run(st, out, full);
      out_rc = STORE_OK;
    } else if (rc == SQLITE_DONE) {
      out_rc = STORE_NOTFOUND;
    } else {
      fail(s, "get run");
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_get(store *base, const char *id, int full, store_run *out) {
  return get_where(S(base), "id = ?", id, full, out);
}

static int sq_find_idem(store *base, const char *key, store_run *out) {
  return get_where(S(base), "idem_key = ?", key, 0, out);
}

static int sq_list(store *base, unsigned state_mask, long long before, int max, store_run *out,
                   int *n, int *more) {
  sqlite_store *s = S(base);
  *n = 0;
  *more = 0;
  char in[128] = "";
  size_t len = 0;
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    if (state_mask & (1u << k))
      len +=
          (size_t)snprintf(in + len, sizeof in - len, "%s'%s'", len ? "," : "", run_state_names[k]);
  if (!len) return STORE_OK;
  char sql[512];
  snprintf(sql, sizeof sql,
           "SELECT " RUN_COLS " FROM runs WHERE state IN (%s) AND (?1 <= 0 OR seq < ?1)"
           " ORDER BY seq DESC LIMIT ?2",
           in);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, sql);
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_int64(st, 1, before);
    sqlite3_bind_int(st, 2, max + 1);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      if (*n == max) {
        *more = 1;
        break;
      }
      read_run(st, &out[(*n)++], 0);
    }
    out_rc = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : fail(s, "list runs");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_transition(store *base, const char *id, run_state from, run_state to, double now_s,
                         const char *result, const char *error, const char *ev_type,
                         const char *ev_data) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  int out = STORE_EIO;
  if (exec(s, "BEGIN IMMEDIATE")) goto done;
  sqlite3_stmt *st = prep(s, "UPDATE runs SET state = ?1,"
                             " attempts = attempts + (?1 = 'running'),"
                             " started = CASE WHEN ?1 = 'running' THEN ?2 ELSE started END,"
                             " finished = CASE WHEN ?1 IN ('succeeded','failed','cancelled')"
                             "   THEN ?2 ELSE finished END,"
                             " fraction = CASE WHEN ?1 IN ('queued','running') THEN 0"
                             "   WHEN ?1 = 'succeeded' THEN 1 ELSE fraction END,"
                             " result = COALESCE(?3, result), error = COALESCE(?4, error)"
                             " WHERE id = ?5 AND state = ?6");
  if (!st) goto rollback;
  sqlite3_bind_text(st, 1, run_state_names[to], -1, SQLITE_STATIC);
  sqlite3_bind_double(st, 2, now_s);
  bind_text(st, 3, result);
  bind_text(st, 4, error);
  sqlite3_bind_text(st, 5, id, -1, SQLITE_TRANSIENT);
  sqlite3_bind_text(st, 6, run_state_names[from], -1, SQLITE_STATIC);
  int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) {
    fail(s, "transition");
    goto rollback;
  }
  if (sqlite3_changes(s->db) == 0) {
    sqlite3_stmt *q = prep(s, "SELECT 1 FROM runs WHERE id = ?");
    out = STORE_CONFLICT;
    if (q) {
      sqlite3_bind_text(q, 1, id, -1, SQLITE_TRANSIENT);
      if (sqlite3_step(q) != SQLITE_ROW) out = STORE_NOTFOUND;
      sqlite3_finalize(q);
    }
    goto rollback;
  }
  if (ev_type && add_event(s, id, ev_type, ev_data, NULL)) goto rollback;
  out = exec(s, "COMMIT") ? STORE_EIO : STORE_OK;
  if (out == STORE_OK) goto done;
rollback:
  exec(s, "ROLLBACK");
done:
  pthread_mutex_unlock(&s->mu);
  return out;
}

static int simple_update(sqlite_store *s, const char *sql, const char *id, double a, double b) {
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, sql);
  int out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, 2, a);
    sqlite3_bind_double(st, 3, b);
    int rc = sqlite3_step(st);
    out = rc == SQLITE_DONE ? (sqlite3_changes(s->db) ? STORE_OK : STORE_NOTFOUND)
                            : fail(s, "update");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out;
}

static int sq_set_progress(store *base, const char *id, double fraction, double sim_t_s) {
  return simple_update(S(base), "UPDATE runs SET fraction = ?2, sim_t = ?3 WHERE id = ?1", id,
                       fraction, sim_t_s);
}

static int sq_set_cancel_requested(store *base, const char *id) {
  return simple_update(S(base), "UPDATE runs SET cancel_requested = 1 + 0 * ?2 * ?3 WHERE id = ?1",
                       id, 0, 0);
}

static int sq_append_event(store *base, const char *id, const char *type, const char *data,
                           long long *seq) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  int rc = add_event(s, id, type, data, seq);
  pthread_mutex_unlock(&s->mu);
  return rc;
}

static int sq_events(store *base, const char *id, long long after, int max, store_event *out,
                     int *n) {
  sqlite_store *s = S(base);
  *n = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(
      s, "SELECT seq, type, data FROM events WHERE run_id = ? AND seq > ? ORDER BY seq LIMIT ?");
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int64(st, 2, after);
    sqlite3_bind_int(st, 3, max);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW && *n < max) {
      store_event *e = &out[(*n)++];
      e->seq = sqlite3_column_int64(st, 0);
      col_copy(st, 1, e->type, sizeof e->type);
      e->data = col_dup(st, 2);
    }
    out_rc = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : fail(s, "events");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_count(store *base, long counts[RUN_STATE_COUNT]) {
  sqlite_store *s = S(base);
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    counts[k] = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "SELECT state, COUNT(*) FROM runs GROUP BY state");
  int out_rc = STORE_EIO;
  if (st) {
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      int k = run_state_from_name((const char *)sqlite3_column_text(st, 0));
      if (k >= 0) counts[k] = (long)sqlite3_column_int64(st, 1);
    }
    out_rc = rc == SQLITE_DONE ? STORE_OK : fail(s, "count");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_ids_in_state(store *base, run_state state, char (*ids)[STORE_ID_LEN], int max,
                           int *n) {
  sqlite_store *s = S(base);
  *n = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "SELECT id FROM runs WHERE state = ? ORDER BY seq LIMIT ?");
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, run_state_names[state], -1, SQLITE_STATIC);
    sqlite3_bind_int(st, 2, max);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW)
      col_copy(st, 0, ids[(*n)++], STORE_ID_LEN);
    out_rc = rc == SQLITE_DONE ? STORE_OK : fail(s, "ids");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_purge(store *base, double before_s, char (*ids)[STORE_ID_LEN], int max, int *n) {
  sqlite_store *s = S(base);
  *n = 0;
  pthread_mutex_lock(&s->mu);
  int out = STORE_EIO;
  if (exec(s, "BEGIN IMMEDIATE")) goto done;
  sqlite3_stmt *st = prep(s, "DELETE FROM runs WHERE state IN ('succeeded','failed','cancelled')"
                             " AND finished < ? RETURNING id");
  if (!st) goto rollback;
  sqlite3_bind_double(st, 1, before_s);
  int rc;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    if (*n < max) col_copy(st, 0, ids[*n], STORE_ID_LEN);
    (*n)++;
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) {
    fail(s, "purge");
    goto rollback;
  }
  if (exec(s, "DELETE FROM events WHERE run_id NOT IN (SELECT id FROM runs)")) goto rollback;
  out = exec(s, "COMMIT") ? STORE_EIO : STORE_OK;
  if (out == STORE_OK) goto done;
rollback:
  exec(s, "ROLLBACK");
done:
  pthread_mutex_unlock(&s->mu);
  return out;
}

/* ---- batches ---- */

#define BATCH_COLS "id, seq, state, name, kind, created, finished, n_runs"

static void read_batch(sqlite3_stmt *st, store_batch *b, int full) {
  memset(b, 0, sizeof *b);
  col_copy(st, 0, b->id, sizeof b->id);
  b->seq = sqlite3_column_int64(st, 1);
  char state[16];
  col_copy(st, 2, state, sizeof state);
  int k = run_state_from_name(state);
  b->state = k < 0 ? RUN_FAILED : (run_state)k;
  col_copy(st, 3, b->name, sizeof b->name);
  col_copy(st, 4, b->kind, sizeof b->kind);
  b->created_s = sqlite3_column_double(st, 5);
  b->finished_s = sqlite3_column_double(st, 6);
  b->n_runs = sqlite3_column_int(st, 7);
  if (full) {
    const unsigned char *t = sqlite3_column_text(st, 8);
    b->definition = t ? strdup((const char *)t) : NULL;
  }
}

static int sq_batch_insert(store *base, const store_batch *b) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "INSERT INTO batches(id, state, name, kind, created, n_runs,"
                             " definition) VALUES(?, ?, ?, ?, ?, ?, ?)");
  int out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, b->id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, run_state_names[b->state], -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, b->name, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 4, b->kind, -1, SQLITE_TRANSIENT);
    sqlite3_bind_double(st, 5, b->created_s);
    sqlite3_bind_int(st, 6, b->n_runs);
    sqlite3_bind_text(st, 7, b->definition ? b->definition : "", -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(st);
    out = rc == SQLITE_DONE         ? STORE_OK
          : rc == SQLITE_CONSTRAINT ? STORE_CONFLICT
                                    : fail(s, "insert batch");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out;
}

static int sq_batch_get(store *base, const char *id, int full, store_batch *out) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, full ? "SELECT " BATCH_COLS ", definition FROM batches WHERE id = ?"
                                  : "SELECT " BATCH_COLS " FROM batches WHERE id = ?");
  int rc_out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
      read_batch(st, out, full);
      rc_out = STORE_OK;
    } else {
      rc_out = rc == SQLITE_DONE ? STORE_NOTFOUND : fail(s, "get batch");
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return rc_out;
}

static int sq_batch_list(store *base, long long before, int max, store_batch *out, int *n,
                         int *more) {
  sqlite_store *s = S(base);
  *n = 0;
  *more = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "SELECT " BATCH_COLS " FROM batches WHERE (?1 <= 0 OR seq < ?1)"
                             " ORDER BY seq DESC LIMIT ?2");
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_int64(st, 1, before);
    sqlite3_bind_int(st, 2, max + 1);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      if (*n == max) {
        *more = 1;
        break;
      }
      read_batch(st, &out[(*n)++], 0);
    }
    out_rc = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : fail(s, "list batches");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_batch_set_state(store *base, const char *id, run_state state, double now_s) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "UPDATE batches SET state = ?2, finished = ?3 WHERE id = ?1");
  int out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, run_state_names[state], -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 3, run_state_terminal(state) ? now_s : 0.0);
    int rc = sqlite3_step(st);
    out = rc != SQLITE_DONE             ? fail(s, "batch state")
          : sqlite3_changes(s->db) == 0 ? STORE_NOTFOUND
                                        : STORE_OK;
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out;
}

static int sq_batch_ids_in_state(store *base, run_state state, char (*ids)[STORE_ID_LEN], int max,
                                 int *n) {
  sqlite_store *s = S(base);
  *n = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "SELECT id FROM batches WHERE state = ? ORDER BY seq LIMIT ?");
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, run_state_names[state], -1, SQLITE_STATIC);
    sqlite3_bind_int(st, 2, max);
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW)
      col_copy(st, 0, ids[(*n)++], STORE_ID_LEN);
    out_rc = rc == SQLITE_DONE ? STORE_OK : fail(s, "batch ids");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_batch_run_put(store *base, const char *id, const store_batch_run *r) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "INSERT OR REPLACE INTO batch_runs(batch_id, idx, run_id, state,"
                             " wall, metrics) VALUES(?, ?, ?, ?, ?, ?)");
  int out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_int(st, 2, r->idx);
    sqlite3_bind_text(st, 3, r->run_id, -1, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 4, run_state_names[r->state], -1, SQLITE_STATIC);
    sqlite3_bind_double(st, 5, r->wall_s);
    bind_text(st, 6, r->metrics);
    out = sqlite3_step(st) == SQLITE_DONE ? STORE_OK : fail(s, "batch run");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out;
}

static int sq_batch_runs(store *base, const char *id, store_batch_run **out, int *n) {
  sqlite_store *s = S(base);
  *out = NULL;
  *n = 0;
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "SELECT idx, run_id, state, wall, metrics FROM batch_runs"
                             " WHERE batch_id = ? ORDER BY idx");
  int out_rc = STORE_EIO, cap = 0;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    int rc;
    out_rc = STORE_OK;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      if (*n == cap) {
        int nc = cap ? 2 * cap : 64;
        store_batch_run *g = realloc(*out, sizeof *g * (size_t)nc);
        if (!g) {
          out_rc = STORE_EIO;
          break;
        }
        *out = g;
        cap = nc;
      }
      store_batch_run *r = &(*out)[(*n)++];
      memset(r, 0, sizeof *r);
      r->idx = sqlite3_column_int(st, 0);
      col_copy(st, 1, r->run_id, sizeof r->run_id);
      char state[16];
      col_copy(st, 2, state, sizeof state);
      int k = run_state_from_name(state);
      r->state = k < 0 ? RUN_FAILED : (run_state)k;
      r->wall_s = sqlite3_column_double(st, 3);
      const unsigned char *t = sqlite3_column_text(st, 4);
      r->metrics = t ? strdup((const char *)t) : NULL;
    }
    if (out_rc == STORE_OK && rc != SQLITE_DONE) out_rc = fail(s, "batch runs");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  if (out_rc != STORE_OK) {
    store_batch_runs_free(*out, *n);
    *out = NULL;
    *n = 0;
  }
  return out_rc;
}

static int sq_query(store *base, const store_filter *f, int max, store_run *out, int *n,
                    int *more) {
  sqlite_store *s = S(base);
  *n = 0;
  *more = 0;
  char in[128] = "";
  size_t len = 0;
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    if (f->state_mask & (1u << k))
      len +=
          (size_t)snprintf(in + len, sizeof in - len, "%s'%s'", len ? "," : "", run_state_names[k]);
  if (!len) return STORE_OK;
  char sql[2048];
  size_t sl = (size_t)snprintf(sql, sizeof sql,
                               "SELECT " RUN_COLS " FROM runs WHERE state IN (%s)"
                               " AND (?1 <= 0 OR seq < ?1) AND (?2 IS NULL OR"
                               " instr(lower(name), lower(?2)) > 0) AND created > ?3",
                               in);
  /* label keys are [A-Za-z0-9._/-] (checked by the caller): safe inside a JSON path */
  for (int i = 0; i < f->nlabels && sl < sizeof sql; i++)
    sl += (size_t)snprintf(sql + sl, sizeof sql - sl,
                           f->label_values[i]
                               ? " AND json_extract(labels, ?%d) IS ?%d"
                               : " AND json_type(labels, ?%d) = 'text' AND ?%d IS NULL",
                           5 + 2 * i, 6 + 2 * i);
  if (sl < sizeof sql) snprintf(sql + sl, sizeof sql - sl, " ORDER BY seq DESC LIMIT ?4");
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, sql);
  int out_rc = STORE_EIO;
  if (st) {
    sqlite3_bind_int64(st, 1, f->before);
    bind_text(st, 2, f->name && *f->name ? f->name : NULL);
    sqlite3_bind_double(st, 3, f->created_after_s);
    sqlite3_bind_int(st, 4, max + 1);
    for (int i = 0; i < f->nlabels; i++) {
      char path[96];
      snprintf(path, sizeof path, "$.\"%s\"", f->label_keys[i]);
      sqlite3_bind_text(st, 5 + 2 * i, path, -1, SQLITE_TRANSIENT);
      bind_text(st, 6 + 2 * i, f->label_values[i]);
    }
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
      if (*n == max) {
        *more = 1;
        break;
      }
      read_run(st, &out[(*n)++], 0);
    }
    out_rc = (rc == SQLITE_ROW || rc == SQLITE_DONE) ? STORE_OK : fail(s, "query runs");
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out_rc;
}

static int sq_set_meta(store *base, const char *id, const char *old_labels, const char *labels,
                       const char *note) {
  sqlite_store *s = S(base);
  pthread_mutex_lock(&s->mu);
  sqlite3_stmt *st = prep(s, "UPDATE runs SET labels = ?2,"
                             " note = CASE WHEN ?3 IS NULL THEN note WHEN ?3 = '' THEN NULL"
                             "   ELSE ?3 END"
                             " WHERE id = ?1 AND COALESCE(labels, '{}') = COALESCE(?4, '{}')");
  int out = STORE_EIO;
  if (st) {
    sqlite3_bind_text(st, 1, id, -1, SQLITE_TRANSIENT);
    bind_text(st, 2, labels && strcmp(labels, "{}") != 0 ? labels : NULL);
    bind_text(st, 3, note);
    bind_text(st, 4, old_labels);
    int rc = sqlite3_step(st);
    if (rc != SQLITE_DONE) {
      out = fail(s, "set meta");
    } else if (sqlite3_changes(s->db)) {
      out = STORE_OK;
    } else {
      sqlite3_stmt *q = prep(s, "SELECT 1 FROM runs WHERE id = ?");
      out = STORE_CONFLICT;
      if (q) {
        sqlite3_bind_text(q, 1, id, -1, SQLITE_TRANSIENT);
        if (sqlite3_step(q) != SQLITE_ROW) out = STORE_NOTFOUND;
        sqlite3_finalize(q);
      }
    }
    sqlite3_finalize(st);
  }
  pthread_mutex_unlock(&s->mu);
  return out;
}

const store_type store_sqlite_type = {
    .name = "sqlite",
    .open = sq_open,
    .close = sq_close,
    .insert = sq_insert,
    .get = sq_get,
    .find_idem = sq_find_idem,
    .list = sq_list,
    .transition = sq_transition,
    .set_progress = sq_set_progress,
    .set_cancel_requested = sq_set_cancel_requested,
    .append_event = sq_append_event,
    .events = sq_events,
    .count = sq_count,
    .ids_in_state = sq_ids_in_state,
    .purge = sq_purge,
    .batch_insert = sq_batch_insert,
    .batch_get = sq_batch_get,
    .batch_list = sq_batch_list,
    .batch_set_state = sq_batch_set_state,
    .batch_ids_in_state = sq_batch_ids_in_state,
    .batch_run_put = sq_batch_run_put,
    .batch_runs = sq_batch_runs,
    .query = sq_query,
    .set_meta = sq_set_meta,
};
