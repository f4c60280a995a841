/* tests/test_store.c - the store interface, one suite run against each backend: SQLite in a
 * temporary directory, and PostgreSQL started by tests/pgtest.c (a fresh database per test).
 * The shared-queue functions (claim, leases, fencing, trajectory chunks) are PostgreSQL's. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/support.h"
#include "tests/pgtest.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "api/file.h"
#include "api/trajectory.h"
#include "server/store.h"
#include "server/traj_db.h"

/* the backend of the group being run, and its PostgreSQL server */
static const store_type *backend;
static pgtest pg;
static int pg_dbs;

typedef struct fx {
  char dir[64];
  char loc[320]; /* the directory (sqlite) or the database URL (postgres) */
  store *st;
} fx;

static int setup(void **state) {
  fx *f = calloc(1, sizeof *f);
  snprintf(f->dir, sizeof f->dir, "/tmp/aerotether-store-XXXXXX");
  assert_non_null(mkdtemp(f->dir));
  if (backend == &store_pg_type) {
    /* a fresh database per test: the migrations run on each */
    char cmd[512];
    snprintf(cmd, sizeof cmd, "%s%s%s %s/createdb -h 127.0.0.1 -p %d -U aerotether t%d",
             pg.user[0] ? "runuser -u " : "", pg.user, pg.user[0] ? " --" : "", pg.bin, pg.port,
             ++pg_dbs);
    assert_int_equal(system(cmd), 0);
    snprintf(f->loc, sizeof f->loc, "postgresql://aerotether@127.0.0.1:%d/t%d", pg.port, pg_dbs);
  } else {
    snprintf(f->loc, sizeof f->loc, "%s", f->dir);
  }
  char err[256];
  int rc = store_open(backend, f->loc, &f->st, err, sizeof err);
  if (rc) print_error("store_open: %s\n", err);
  assert_int_equal(rc, 0);
  *state = f;
  return 0;
}

static int teardown(void **state) {
  fx *f = *state;
  store_close(f->st);
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", f->dir);
  if (system(cmd) != 0) print_error("cannot remove %s\n", f->dir);
  free(f);
  return 0;
}

static int setup_sqlite(void **state) {
  backend = &store_sqlite_type;
  return setup(state);
}

static int setup_pg(void **state) {
  backend = &store_pg_type;
  return setup(state);
}

static int group_pg(void **state) {
  (void)state;
  return pgtest_start(&pg);
}

static int group_pg_end(void **state) {
  (void)state;
  pgtest_stop(&pg);
  return 0;
}

static store_run make_run(const char *id, const char *key) {
  store_run r;
  memset(&r, 0, sizeof r);
  snprintf(r.id, sizeof r.id, "%s", id);
  r.state = RUN_QUEUED;
  snprintf(r.name, sizeof r.name, "n-%s", id);
  snprintf(r.hash, sizeof r.hash, "sha256:%064d", 1);
  if (key) snprintf(r.idem_key, sizeof r.idem_key, "%s", key);
  r.created_s = 1000.0;
  r.scenario = (char *)(uintptr_t) "{\"points\":[]}";
  return r;
}

static void test_insert_get_conflict(void **state) {
  fx *f = *state;
  store_run r = make_run("a1", "key-1");
  assert_int_equal(store_insert(f->st, &r, "queued", "{\"x\":1}"), STORE_OK);
  assert_int_equal(store_insert(f->st, &r, "queued", NULL), STORE_CONFLICT); /* same id */
  store_run r2 = make_run("a2", "key-1");
  assert_int_equal(store_insert(f->st, &r2, "queued", NULL), STORE_CONFLICT); /* same key */
  store_run g;
  assert_int_equal(store_get(f->st, "a1", 1, &g), STORE_OK);
  assert_string_equal(g.id, "a1");
  assert_string_equal(g.name, "n-a1");
  assert_int_equal(g.state, RUN_QUEUED);
  assert_string_equal(g.scenario, "{\"points\":[]}");
  assert_null(g.result);
  assert_null(g.error);
  store_run_clear(&g);
  assert_int_equal(store_get(f->st, "nope", 0, &g), STORE_NOTFOUND);
  assert_int_equal(store_find_idem(f->st, "key-1", &g), STORE_OK);
  assert_string_equal(g.id, "a1");
  store_run_clear(&g);
  assert_int_equal(store_find_idem(f->st, "key-2", &g), STORE_NOTFOUND);
}

static void test_transitions_and_events(void **state) {
  fx *f = *state;
  store_run r = make_run("b1", NULL);
  assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
  /* only from the right state */
  assert_int_equal(
      store_transition(f->st, "b1", RUN_RUNNING, RUN_SUCCEEDED, 5, "{}", NULL, "succeeded", "{}"),
      STORE_CONFLICT);
  assert_int_equal(
      store_transition(f->st, "zz", RUN_QUEUED, RUN_RUNNING, 5, NULL, NULL, NULL, NULL),
      STORE_NOTFOUND);
  assert_int_equal(
      store_transition(f->st, "b1", RUN_QUEUED, RUN_RUNNING, 2000, NULL, NULL, "running", "{}"),
      STORE_OK);
  assert_int_equal(store_set_progress(f->st, "b1", 0.5, 12.5), STORE_OK);
  long long seq = 0;
  assert_int_equal(store_append_event(f->st, "b1", "progress", "{\"fraction\":0.5}", &seq),
                   STORE_OK);
  assert_int_equal(seq, 3);
  store_run g;
  assert_int_equal(store_get(f->st, "b1", 0, &g), STORE_OK);
  assert_int_equal(g.state, RUN_RUNNING);
  assert_int_equal(g.attempts, 1);
  assert_true(g.started_s == 2000);
  assert_true(g.fraction == 0.5 && g.sim_t_s == 12.5);
  store_run_clear(&g);
  assert_int_equal(store_transition(f->st, "b1", RUN_RUNNING, RUN_SUCCEEDED, 2100, "{\"ok\":1}",
                                    NULL, "succeeded", "{\"status\":\"succeeded\"}"),
                   STORE_OK);
  assert_int_equal(store_get(f->st, "b1", 1, &g), STORE_OK);
  assert_int_equal(g.state, RUN_SUCCEEDED);
  assert_true(g.finished_s == 2100 && g.fraction == 1.0);
  assert_string_equal(g.result, "{\"ok\":1}");
  store_run_clear(&g);
  store_event ev[8];
  int n = 0;
  assert_int_equal(store_events(f->st, "b1", 0, 8, ev, &n), STORE_OK);
  assert_int_equal(n, 4);
  const char *types[] = {"queued", "running", "progress", "succeeded"};
  for (int i = 0; i < n; i++) {
    assert_int_equal(ev[i].seq, i + 1);
    assert_string_equal(ev[i].type, types[i]);
  }
  store_events_clear(ev, n);
  assert_int_equal(store_events(f->st, "b1", 2, 8, ev, &n), STORE_OK);
  assert_int_equal(n, 2);
  assert_int_equal(ev[0].seq, 3);
  store_events_clear(ev, n);
  assert_int_equal(store_events(f->st, "b1", 1, 1, ev, &n), STORE_OK); /* max honoured */
  assert_int_equal(n, 1);
  store_events_clear(ev, n);
}

static void test_list_pages_counts(void **state) {
  fx *f = *state;
  char id[16];
  for (int i = 0; i < 7; i++) {
    snprintf(id, sizeof id, "c%d", i);
    store_run r = make_run(id, NULL);
    assert_int_equal(store_insert(f->st, &r, NULL, NULL), STORE_OK);
  }
  assert_int_equal(
      store_transition(f->st, "c3", RUN_QUEUED, RUN_CANCELLED, 1, NULL, NULL, NULL, NULL), 0);
  store_run out[3];
  int n = 0, more = 0;
  long long before = 0;
  int total = 0;
  char last[STORE_ID_LEN] = "c9";
  do {
    assert_int_equal(store_list(f->st, 1u << RUN_QUEUED, before, 3, out, &n, &more), STORE_OK);
    for (int i = 0; i < n; i++) {
      assert_true(strcmp(out[i].id, last) < 0); /* newest first */
      assert_string_not_equal(out[i].id, "c3");
      memcpy(last, out[i].id, sizeof last);
      store_run_clear(&out[i]);
    }
    total += n;
    before = n ? out[n - 1].seq : 0;
  } while (more);
  assert_int_equal(total, 6);
  long counts[RUN_STATE_COUNT];
  assert_int_equal(store_count(f->st, counts), STORE_OK);
  assert_int_equal(counts[RUN_QUEUED], 6);
  assert_int_equal(counts[RUN_CANCELLED], 1);
  char ids[8][STORE_ID_LEN];
  assert_int_equal(store_ids_in_state(f->st, RUN_QUEUED, ids, 8, &n), STORE_OK);
  assert_int_equal(n, 6);
  assert_string_equal(ids[0], "c0"); /* oldest first */
  /* purge: only terminal runs finished before the cutoff */
  assert_int_equal(store_purge(f->st, 0.5, ids, 8, &n), STORE_OK);
  assert_int_equal(n, 0);
  assert_int_equal(store_purge(f->st, 10, ids, 8, &n), STORE_OK);
  assert_int_equal(n, 1);
  assert_string_equal(ids[0], "c3");
  store_run g;
  assert_int_equal(store_get(f->st, "c3", 0, &g), STORE_NOTFOUND);
}

static void test_survives_reopen(void **state) {
  fx *f = *state;
  store_run r = make_run("d1", "k");
  assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
  assert_int_equal(
      store_transition(f->st, "d1", RUN_QUEUED, RUN_RUNNING, 3, NULL, NULL, "running", "{}"), 0);
  store_close(f->st);
  char err[256];
  assert_int_equal(store_open(backend, f->loc, &f->st, err, sizeof err), 0);
  store_run g;
  assert_int_equal(store_get(f->st, "d1", 1, &g), STORE_OK);
  assert_int_equal(g.state, RUN_RUNNING);
  assert_int_equal(g.attempts, 1);
  assert_string_equal(g.idem_key, "k");
  store_run_clear(&g);
  if (backend == &store_sqlite_type) {
    char wal[128];
    snprintf(wal, sizeof wal, "%s/aerotether.db", f->dir);
    assert_int_equal(access(wal, F_OK), 0);
  }
}

static void test_names(void **state) {
  (void)state;
  for (int k = 0; k < RUN_STATE_COUNT; k++)
    assert_int_equal(run_state_from_name(run_state_names[k]), k);
  assert_int_equal(run_state_from_name("done"), -1);
  assert_null(store_type_by_name("mysql"));
  assert_ptr_equal(store_type_by_name("sqlite"), &store_sqlite_type);
  assert_ptr_equal(store_type_by_name("postgres"), &store_pg_type);
  assert_ptr_equal(store_type_for_location("./data"), &store_sqlite_type);
  assert_ptr_equal(store_type_for_location("postgres://u@h/db"), &store_pg_type);
  assert_ptr_equal(store_type_for_location("postgresql://h:5433/db"), &store_pg_type);
}

/* Labels and note (issue 19): stored at insert, read back by get and list, replaced by
 * set_meta compare-and-set on the stored labels (a stale expectation is a conflict). */
static void test_labels_and_note(void **state) {
  fx *f = *state;
  store_run r = make_run("m1", NULL);
  r.labels = (char *)(uintptr_t) "{\"study\":\"grid\"}";
  r.note = (char *)(uintptr_t) "first";
  assert_int_equal(store_insert(f->st, &r, "queued", NULL), STORE_OK);
  store_run g;
  assert_int_equal(store_get(f->st, "m1", 0, &g), STORE_OK);
  assert_string_equal(g.labels, "{\"study\":\"grid\"}");
  assert_string_equal(g.note, "first");
  store_run_clear(&g);
  assert_int_equal(store_set_meta(f->st, "m1", "{\"study\":\"grid\"}", "{\"study\":\"mc\"}", NULL),
                   STORE_OK);
  assert_int_equal(store_set_meta(f->st, "m1", "{\"study\":\"grid\"}", "{}", NULL),
                   STORE_CONFLICT); /* the labels changed since */
  assert_int_equal(store_set_meta(f->st, "nope", NULL, "{}", NULL), STORE_NOTFOUND);
  assert_int_equal(store_get(f->st, "m1", 0, &g), STORE_OK);
  assert_string_equal(g.labels, "{\"study\":\"mc\"}");
  assert_string_equal(g.note, "first"); /* NULL note: unchanged */
  store_run_clear(&g);
  assert_int_equal(store_set_meta(f->st, "m1", "{\"study\":\"mc\"}", "{}", ""), STORE_OK);
  assert_int_equal(store_get(f->st, "m1", 0, &g), STORE_OK);
  assert_null(g.labels); /* none stored */
  assert_null(g.note);   /* "" clears it */
  store_run_clear(&g);
}

/* Both backends record their applied schema versions in schema_migrations; opening again
 * applies nothing twice. */
static void test_migrations_recorded(void **state) {
  fx *f = *state;
  char cmd[700];
  if (backend == &store_pg_type)
    snprintf(cmd, sizeof cmd,
             "psql -X -q -t -A '%s' -c 'SELECT count(*), min(version), max(version) FROM "
             "schema_migrations'",
             f->loc);
  else
    snprintf(cmd, sizeof cmd,
             "sqlite3 %s/aerotether.db 'SELECT count(*), min(version), max(version) FROM "
             "schema_migrations' 2>/dev/null || python3 -c \"import sqlite3; "
             "print('|'.join(map(str, sqlite3.connect('%s/aerotether.db').execute('SELECT "
             "count(*), min(version), max(version) FROM schema_migrations').fetchone())))\"",
             f->dir, f->dir);
  for (int round = 0; round < 2; round++) {
    FILE *p = popen(cmd, "r");
    assert_non_null(p);
    int count = 0, lo = 0, hi = 0;
    assert_int_equal(fscanf(p, "%d|%d|%d", &count, &lo, &hi), 3);
    pclose(p);
    assert_int_equal(lo, 1);
    assert_true(hi >= 2);
    assert_int_equal(count, hi); /* every version once */
    store_close(f->st);
    char err[256];
    assert_int_equal(store_open(backend, f->loc, &f->st, err, sizeof err), 0);
  }
}

static void claim_expect(fx *f, const char *owner, const char *want_id, store_run *out) {
  int rc = store_claim(f->st, "r1", owner, 5000, 30, out);
  if (!want_id) {
    assert_int_equal(rc, STORE_NOTFOUND);
    return;
  }
  assert_int_equal(rc, STORE_OK);
  assert_string_equal(out->id, want_id);
}

/* A claim sets the lease and bumps the token; the worker's writes need the token; after a
 * re-queue and a new claim the old token is fenced everywhere. */
static void test_claim_lease_fencing(void **state) {
  fx *f = *state;
  if (!store_shared(f->st)) { /* sqlite: the queue is the process's own */
    store_run g;
    assert_int_equal(store_claim(f->st, "r", "o", 1, 1, &g), STORE_EIO);
    return;
  }
  store_run r = make_run("e1", NULL);
  assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
  store_run c;
  claim_expect(f, "r1/a", "e1", &c);
  assert_int_equal(c.state, RUN_RUNNING);
  assert_int_equal(c.attempts, 1);
  assert_string_equal(c.replica, "r1");
  assert_string_equal(c.scenario, "{\"points\":[]}");
  assert_true(c.lease_expires_s == 5030);
  long long t1 = c.lease_token;
  assert_true(t1 >= 1);
  store_run_clear(&c);
  claim_expect(f, "r1/a", NULL, &c); /* nothing else queued */
  long long seq = 0;
  assert_int_equal(store_append_event_fenced(f->st, "e1", "running", "{}", t1, &seq), STORE_OK);
  assert_int_equal(seq, 2);
  int cancel = -1;
  assert_int_equal(store_renew(f->st, "e1", t1, 5010, 30, 0.25, 3.0, &cancel), STORE_OK);
  assert_int_equal(cancel, 0);
  assert_int_equal(store_set_cancel_requested(f->st, "e1"), STORE_OK);
  assert_int_equal(store_renew(f->st, "e1", t1, 5011, 30, -1, 0, &cancel), STORE_OK);
  assert_int_equal(cancel, 1);
  store_run g;
  assert_int_equal(store_get(f->st, "e1", 0, &g), STORE_OK);
  assert_true(g.fraction == 0.25 && g.sim_t_s == 3.0 && g.lease_expires_s == 5041);
  store_run_clear(&g);
  /* a wrong token is fenced */
  assert_int_equal(store_append_event_fenced(f->st, "e1", "progress", "{}", t1 + 7, NULL),
                   STORE_FENCED);
  assert_int_equal(store_renew(f->st, "e1", t1 + 7, 5012, 30, 0.5, 4, NULL), STORE_FENCED);
  assert_int_equal(store_transition_fenced(f->st, "e1", RUN_RUNNING, RUN_SUCCEEDED, 5013, "{}",
                                           NULL, "succeeded", "{}", t1 + 7),
                   STORE_FENCED);
  /* the lease has not expired: not reclaimable */
  assert_int_equal(store_transition_fenced(f->st, "e1", RUN_RUNNING, RUN_QUEUED, 5020, NULL, NULL,
                                           "requeued", "{}", STORE_TOKEN_EXPIRED),
                   STORE_CONFLICT);
  /* it has by 6000: re-queued, claimed again (token + 2: the reclaim bumped it, then the
   * claim), and the first worker's writes are all rejected */
  assert_int_equal(store_transition_fenced(f->st, "e1", RUN_RUNNING, RUN_QUEUED, 6000, NULL, NULL,
                                           "requeued", "{}", STORE_TOKEN_EXPIRED),
                   STORE_OK);
  assert_int_equal(store_append_event_fenced(f->st, "e1", "progress", "{}", t1, NULL),
                   STORE_FENCED);
  claim_expect(f, "r2/b", "e1", &c);
  assert_int_equal(c.attempts, 2);
  assert_int_equal(c.lease_token, t1 + 2);
  store_run_clear(&c);
  assert_int_equal(store_renew(f->st, "e1", t1, 6001, 30, 0.9, 9, NULL), STORE_FENCED);
  assert_int_equal(store_transition_fenced(f->st, "e1", RUN_RUNNING, RUN_SUCCEEDED, 6002,
                                           "{\"late\":1}", NULL, "succeeded", "{}", t1),
                   STORE_FENCED);
  assert_int_equal(store_transition_fenced(f->st, "e1", RUN_RUNNING, RUN_SUCCEEDED, 6003,
                                           "{\"ok\":2}", NULL, "succeeded", "{}", t1 + 2),
                   STORE_OK);
  assert_int_equal(store_get(f->st, "e1", 1, &g), STORE_OK);
  assert_int_equal(g.state, RUN_SUCCEEDED);
  assert_string_equal(g.result, "{\"ok\":2}");
  store_run_clear(&g);
  /* after the end nothing fenced by the winning token writes either */
  assert_int_equal(store_append_event_fenced(f->st, "e1", "progress", "{}", t1 + 2, NULL),
                   STORE_FENCED);
  store_event ev[8];
  int n = 0;
  assert_int_equal(store_events(f->st, "e1", 0, 8, ev, &n), STORE_OK);
  const char *types[] = {"queued", "running", "requeued", "succeeded"};
  assert_int_equal(n, 4);
  for (int i = 0; i < n; i++) {
    assert_int_equal(ev[i].seq, i + 1);
    assert_string_equal(ev[i].type, types[i]);
  }
  store_events_clear(ev, n);
}

typedef struct claimer {
  const store_type *t;
  const char *loc;
  char owner[16];
  int got;
  char ids[40][STORE_ID_LEN];
} claimer;

static void *claim_loop(void *arg) {
  claimer *c = arg;
  store *st = NULL;
  char err[256];
  if (store_open(c->t, c->loc, &st, err, sizeof err) != STORE_OK) return NULL;
  store_run r;
  while (c->got < 40 && store_claim(st, "r", c->owner, 100, 30, &r) == STORE_OK) {
    snprintf(c->ids[c->got++], STORE_ID_LEN, "%s", r.id);
    store_run_clear(&r);
  }
  store_close(st);
  return NULL;
}

/* Interactive before normal before batch, FIFO within; four claimers on their own
 * connections never get the same run and together get every run. */
static void test_claim_order_and_concurrency(void **state) {
  fx *f = *state;
  assert_true(store_shared(f->st));
  const int prio[] = {2, 1, 2, 0, 1, 0};
  const char *order[] = {"p3", "p5", "p1", "p4", "p0", "p2"};
  for (int i = 0; i < 6; i++) {
    char id[8];
    snprintf(id, sizeof id, "p%d", i);
    store_run r = make_run(id, NULL);
    r.priority = prio[i];
    assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
  }
  for (int i = 0; i < 6; i++) {
    store_run c;
    claim_expect(f, "o", order[i], &c);
    store_run_clear(&c);
  }
  enum { RUNS = 120, CLAIMERS = 4 };
  for (int i = 0; i < RUNS; i++) {
    char id[8];
    snprintf(id, sizeof id, "q%d", i);
    store_run r = make_run(id, NULL);
    assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
  }
  claimer cl[CLAIMERS];
  pthread_t th[CLAIMERS];
  memset(cl, 0, sizeof cl);
  for (int i = 0; i < CLAIMERS; i++) {
    cl[i].t = backend;
    cl[i].loc = f->loc;
    snprintf(cl[i].owner, sizeof cl[i].owner, "o%d", i);
    assert_int_equal(pthread_create(&th[i], NULL, claim_loop, &cl[i]), 0);
  }
  int seen[RUNS] = {0}, total = 0;
  for (int i = 0; i < CLAIMERS; i++) {
    pthread_join(th[i], NULL);
    for (int k = 0; k < cl[i].got; k++) {
      int idx = atoi(cl[i].ids[k] + 1);
      assert_true(idx >= 0 && idx < RUNS);
      seen[idx]++;
      total++;
    }
  }
  assert_int_equal(total, RUNS);
  for (int i = 0; i < RUNS; i++)
    assert_int_equal(seen[i], 1);
  long counts[RUN_STATE_COUNT];
  assert_int_equal(store_count(f->st, counts), STORE_OK);
  assert_int_equal(counts[RUN_RUNNING], RUNS + 6);
  assert_int_equal(counts[RUN_QUEUED], 0);
}

static void test_expired_lease_reclaim(void **state) {
  fx *f = *state;
  assert_true(store_shared(f->st));
  for (int i = 0; i < 3; i++) {
    char id[8];
    snprintf(id, sizeof id, "x%d", i);
    store_run r = make_run(id, NULL);
    assert_int_equal(store_insert(f->st, &r, "queued", "{}"), STORE_OK);
    store_run c;
    assert_int_equal(store_claim(f->st, "r", "o", 100.0 * i, 30, &c), STORE_OK);
    store_run_clear(&c);
  }
  char ids[4][STORE_ID_LEN];
  int n = 0;
  assert_int_equal(store_expired(f->st, 29, ids, 4, &n), STORE_OK);
  assert_int_equal(n, 0);
  assert_int_equal(store_expired(f->st, 131, ids, 4, &n), STORE_OK); /* x0 (30) and x1 (130) */
  assert_int_equal(n, 2);
  assert_string_equal(ids[0], "x0");
  assert_string_equal(ids[1], "x1");
  assert_int_equal(store_expired(f->st, 1000, ids, 1, &n), STORE_OK); /* max honoured */
  assert_int_equal(n, 1);
}

/* Inserts run id and claims it (replica "r", owner "o", a 30 s lease): its lease token. */
static long long claimed_run(store *st, const char *id) {
  store_run r = make_run(id, NULL);
  assert_int_equal(store_insert(st, &r, "queued", "{}"), STORE_OK);
  store_run c;
  assert_int_equal(store_claim(st, "r", "o", 1, 30, &c), STORE_OK);
  long long tok = c.lease_token;
  store_run_clear(&c);
  return tok;
}

static void test_chunks(void **state) {
  fx *f = *state;
  assert_true(store_shared(f->st));
  long long tok = claimed_run(f->st, "k1");
  unsigned char blob[3000];
  for (int i = 0; i < (int)sizeof blob; i++)
    blob[i] = (unsigned char)(i * 7); /* every byte value, NULs included */
  assert_int_equal(store_chunk_clear(f->st, "k1", tok), STORE_OK);
  for (int i = 0; i < 5; i++)
    assert_int_equal(store_chunk_put(f->st, "k1", tok, i, i, i + 0.5, 9999, blob, sizeof blob - i),
                     STORE_OK);
  assert_int_equal(store_chunk_put(f->st, "k1", tok + 1, 5, 5, 6, 1, blob, 1), STORE_FENCED);
  assert_int_equal(store_chunk_clear(f->st, "k1", tok + 1), STORE_FENCED);
  store_chunk ch[3];
  int n = 0;
  assert_int_equal(store_chunks(f->st, "k1", 2, 3, ch, &n), STORE_OK);
  assert_int_equal(n, 3);
  for (int i = 0; i < n; i++) {
    assert_int_equal(ch[i].idx, i + 2);
    assert_true(ch[i].t0_s == i + 2 && ch[i].t1_s == i + 2.5 && ch[i].raw_len == 9999);
    assert_int_equal(ch[i].len, sizeof blob - (size_t)(i + 2));
    assert_memory_equal(ch[i].data, blob, ch[i].len);
  }
  store_chunks_clear(ch, n);
  assert_int_equal(store_chunks(f->st, "k1", 5, 3, ch, &n), STORE_OK);
  assert_int_equal(n, 0);
  /* purge removes them with the run */
  assert_int_equal(
      store_transition_fenced(f->st, "k1", RUN_RUNNING, RUN_FAILED, 2, NULL, "{}", NULL, NULL, tok),
      STORE_OK);
  char ids[2][STORE_ID_LEN];
  assert_int_equal(store_purge(f->st, 10, ids, 2, &n), STORE_OK);
  assert_int_equal(n, 1);
  assert_int_equal(store_chunks(f->st, "k1", 0, 3, ch, &n), STORE_OK);
  assert_int_equal(n, 0);
}

/* A run's trajectory file through the shared store (server/traj_db.c): a binary file of
 * several chunks (whole rows each, chunk 0 with the header, the time span of their rows)
 * and a text CSV file of an earlier version both come back byte for byte, and read the
 * same through the one reader. */
static void test_traj_db_formats(void **state) {
  fx *f = *state;
  long long tok = claimed_run(f->st, "k1");
  enum { NCH = 129, ROWS = 2500 }; /* 1040-byte rows: 2.6 MB, 3 chunks */
  sim_channel *chs = calloc(NCH, sizeof *chs);
  for (int k = 0; k < NCH; k++) {
    snprintf(chs[k].name, sizeof chs[k].name, "p%d.x", k);
    chs[k].unit = "m";
  }
  sim_channels ch = {.n = NCH, .ch = chs};
  double *row = calloc(NCH, sizeof *row);
  char src[2][128], back[2][128];
  for (int fmt = 0; fmt < 2; fmt++) { /* 0: binary, 1: text CSV */
    snprintf(src[fmt], sizeof src[fmt], "%s/src%d", f->dir, fmt);
    snprintf(back[fmt], sizeof back[fmt], "%s/back%d", f->dir, fmt);
    FILE *o = fopen(src[fmt], "wb");
    assert_int_equal((fmt ? api_traj_write_header : api_traj_bin_write_header)(o, &ch), 0);
    for (int i = 0; i < ROWS; i++) {
      for (int k = 0; k < NCH; k++)
        row[k] = sin(0.01 * i + k) / 3.0;
      assert_int_equal((fmt ? api_traj_write_row : api_traj_bin_write_row)(o, 0.1 * i, row, NCH),
                       0);
    }
    fclose(o);
    double bytes = 0;
    assert_int_equal(traj_db_upload(f->st, "k1", tok, src[fmt], &bytes), STORE_OK);
    assert_true(bytes > 0);
    if (fmt == 0) {
      store_chunk cs[4];
      int n = 0;
      assert_int_equal(store_chunks(f->st, "k1", 0, 4, cs, &n), STORE_OK);
      assert_int_equal(n, 3);
      long long h = api_traj_bin_header_bytes(&ch), rb = api_traj_bin_row_bytes(NCH);
      long long rows0 = (cs[0].raw_len - h) / rb;
      assert_int_equal((cs[0].raw_len - h) % rb, 0);
      assert_int_equal(cs[1].raw_len % rb, 0);
      assert_true(cs[0].t0_s == 0 && cs[0].t1_s == 0.1 * (double)(rows0 - 1));
      assert_true(cs[1].t0_s == 0.1 * (double)rows0);
      assert_true(cs[2].t1_s == 0.1 * (ROWS - 1));
      print_message("      binary trajectory: %d rows x %d values, %.0f B stored compressed "
                    "(%.1f B a row)\n",
                    ROWS, NCH + 1, bytes, bytes / ROWS);
      store_chunks_clear(cs, n);
    } else {
      print_message("      text trajectory: %.0f B stored compressed (%.1f B a row)\n", bytes,
                    bytes / ROWS);
    }
    assert_int_equal(traj_db_fetch(f->st, "k1", back[fmt]), STORE_OK);
    support_assert_same_file(src[fmt], back[fmt]);
  }
  /* the two fetched files read the same */
  api_traj_reader *rd[2];
  for (int fmt = 0; fmt < 2; fmt++)
    assert_int_equal(api_traj_open(back[fmt], &rd[fmt]), API_TRAJ_OK);
  assert_int_equal(api_traj_is_binary(rd[0]), 1);
  int rows = 0;
  while (api_traj_next(rd[0]) == 1) {
    assert_int_equal(api_traj_next(rd[1]), 1);
    for (int k = 0; k <= NCH; k += 16)
      assert_string_equal(api_traj_text(rd[0], 0, k), api_traj_text(rd[1], 0, k));
    rows++;
  }
  assert_int_equal(rows, ROWS);
  assert_int_equal(api_traj_next(rd[1]), 0);
  api_traj_close(rd[0]);
  api_traj_close(rd[1]);
  free(row);
  free(chs);
}

/* The batch tables: insert, get (with and without the definition), pages, states, run
 * rows replaced by index. */
static void test_batches(void **state) {
  fx *f = *state;
  for (int i = 0; i < 5; i++) {
    store_batch b;
    memset(&b, 0, sizeof b);
    snprintf(b.id, sizeof b.id, "b%d", i);
    b.state = RUN_RUNNING;
    snprintf(b.name, sizeof b.name, "grid %d", i);
    snprintf(b.kind, sizeof b.kind, "sweep");
    b.created_s = 100 + i;
    b.n_runs = 10 * (i + 1);
    b.definition = (char *)(uintptr_t) "{\"kind\":\"sweep\"}";
    assert_int_equal(store_batch_insert(f->st, &b), STORE_OK);
    if (i == 0) assert_int_equal(store_batch_insert(f->st, &b), STORE_CONFLICT);
  }
  store_batch g;
  assert_int_equal(store_batch_get(f->st, "b2", 1, &g), STORE_OK);
  assert_string_equal(g.name, "grid 2");
  assert_string_equal(g.kind, "sweep");
  assert_int_equal(g.n_runs, 30);
  assert_true(g.created_s == 102);
  assert_string_equal(g.definition, "{\"kind\":\"sweep\"}");
  store_batch_clear(&g);
  assert_int_equal(store_batch_get(f->st, "b2", 0, &g), STORE_OK);
  assert_null(g.definition);
  assert_int_equal(store_batch_get(f->st, "zz", 0, &g), STORE_NOTFOUND);
  store_batch page[2];
  int n = 0, more = 0, total = 0;
  long long before = 0;
  do {
    assert_int_equal(store_batch_list(f->st, before, 2, page, &n, &more), STORE_OK);
    total += n;
    before = n ? page[n - 1].seq : 0;
  } while (more);
  assert_int_equal(total, 5);
  assert_int_equal(store_batch_set_state(f->st, "b1", RUN_SUCCEEDED, 500), STORE_OK);
  assert_int_equal(store_batch_set_state(f->st, "zz", RUN_SUCCEEDED, 500), STORE_NOTFOUND);
  assert_int_equal(store_batch_get(f->st, "b1", 0, &g), STORE_OK);
  assert_int_equal(g.state, RUN_SUCCEEDED);
  assert_true(g.finished_s == 500);
  char ids[8][STORE_ID_LEN];
  assert_int_equal(store_batch_ids_in_state(f->st, RUN_RUNNING, ids, 8, &n), STORE_OK);
  assert_int_equal(n, 4);
  assert_string_equal(ids[0], "b0");
  store_batch_run br = {.idx = 3, .state = RUN_QUEUED};
  snprintf(br.run_id, sizeof br.run_id, "run-3");
  assert_int_equal(store_batch_run_put(f->st, "b0", &br), STORE_OK);
  br.idx = 1;
  snprintf(br.run_id, sizeof br.run_id, "run-1");
  assert_int_equal(store_batch_run_put(f->st, "b0", &br), STORE_OK);
  br.state = RUN_SUCCEEDED; /* the same index again: replaced */
  br.wall_s = 2.5;
  br.metrics = (char *)(uintptr_t) "{\"tension_max_N\":1200}";
  assert_int_equal(store_batch_run_put(f->st, "b0", &br), STORE_OK);
  store_batch_run *rows = NULL;
  assert_int_equal(store_batch_runs(f->st, "b0", &rows, &n), STORE_OK);
  assert_int_equal(n, 2);
  assert_int_equal(rows[0].idx, 1);
  assert_string_equal(rows[0].run_id, "run-1");
  assert_int_equal(rows[0].state, RUN_SUCCEEDED);
  assert_true(rows[0].wall_s == 2.5);
  assert_string_equal(rows[0].metrics, "{\"tension_max_N\":1200}");
  assert_int_equal(rows[1].idx, 3);
  assert_null(rows[1].metrics);
  store_batch_runs_free(rows, n);
  assert_int_equal(store_batch_runs(f->st, "b4", &rows, &n), STORE_OK);
  assert_int_equal(n, 0);
  store_batch_runs_free(rows, n);
}

/* Every test on both backends (their names say which); the PostgreSQL server is started
 * once for the binary, with a fresh database per test. */
#define BOTH(t)                                                                                    \
  {"sqlite/" #t, t, setup_sqlite, teardown, NULL}, {                                               \
    "postgres/" #t, t, setup_pg, teardown, NULL                                                    \
  }

/* The shared queue's own tests (SQLite has no shared queue: test_claim_lease_fencing checks
 * that it refuses claims). */
#define PG_ONLY(t)                                                                                 \
  { "postgres/" #t, t, setup_pg, teardown, NULL }

int main(void) {
  const struct CMUnitTest tests[] = {
      BOTH(test_insert_get_conflict),
      BOTH(test_transitions_and_events),
      BOTH(test_list_pages_counts),
      BOTH(test_survives_reopen),
      BOTH(test_migrations_recorded),
      BOTH(test_batches),
      BOTH(test_labels_and_note),
      BOTH(test_claim_lease_fencing),
      PG_ONLY(test_claim_order_and_concurrency),
      PG_ONLY(test_expired_lease_reclaim),
      PG_ONLY(test_chunks),
      PG_ONLY(test_traj_db_formats),
      cmocka_unit_test(test_names),
  };
  return cmocka_run_group_tests(tests, group_pg, group_pg_end);
}
