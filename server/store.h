/* server/store.h - persistence of runs and their events, behind one interface.
 *
 * DESIGN
 * A store keeps every run (its scenario text, state, progress, timestamps, result
 * JSON, error JSON, trajectory file name) and the ordered event log of each run (what
 * SSE streams replay). Backends are const type objects (store_sqlite_type: one process;
 * store_pg_type: PostgreSQL shared by several replicas, server/store_pg.c) chosen by name
 * or by the --store value; every public function below dispatches through s->type.
 * A shared backend also implements the queue (claim with a lease and a fencing token,
 * fenced writes, expired leases, trajectory chunks): store_shared() tells.
 * A store is shared by HTTP threads and worker threads: every backend must be safe to
 * call from any thread. State transitions that race (a worker claiming a queued run
 * vs. a user cancelling it) are single conditional updates inside the backend, so the
 * loser sees STORE_CONFLICT and nobody needs a lock outside the store.
 *
 * Run states: queued -> running -> succeeded | failed | cancelled; running -> queued
 * when the server shuts down or restarts (attempts counts the starts).
 */
#ifndef SERVER_STORE_H
#define SERVER_STORE_H

#include <stddef.h>

typedef enum {
  RUN_QUEUED,
  RUN_RUNNING,
  RUN_SUCCEEDED,
  RUN_FAILED,
  RUN_CANCELLED,
  RUN_STATE_COUNT
} run_state;
extern const char *const run_state_names[RUN_STATE_COUNT];
/* Index of a state name, or -1. */
int run_state_from_name(const char *name);
static inline int run_state_terminal(run_state s) {
  return s >= RUN_SUCCEEDED;
}

enum {
  STORE_OK = 0,
  STORE_NOTFOUND = 1, /* no such run */
  STORE_CONFLICT = 2, /* the run is not in the state the update requires; or duplicate key */
  STORE_FENCED = 3,   /* the write carried a lease token that is no longer the run's (shared
                       * queue: another worker has claimed the run since) */
  STORE_EIO = -1      /* backend failure (logged) */
};

#define STORE_ID_LEN 33 /* 32 hex digits + NUL */

typedef struct store_run {
  char id[STORE_ID_LEN];
  long long seq; /* insertion order, the list cursor */
  run_state state;
  char name[96];                           /* scenario name */
  char hash[72];                           /* scenario hash, "sha256:<64 hex>" */
  char idem_key[128];                      /* Idempotency-Key given at submission, "" if none */
  double created_s, started_s, finished_s; /* unix time (s); 0 = not yet */
  double fraction;                         /* progress 0..1 */
  double sim_t_s;                          /* simulated time reached (s) */
  int attempts;                            /* times a worker started it */
  int cancel_requested;                    /* a cancel was asked while it ran */
  char *scenario;                          /* scenario JSON text (owned; NULL when not loaded) */
  char *result; /* summary JSON text (owned; NULL if none or not loaded) */
  char *error;  /* error JSON text (owned; NULL if none) */
  char *labels; /* labels: a JSON object of string values (owned; NULL = none); always loaded */
  char *note;   /* free text note (owned; NULL = none); always loaded */
  /* shared-queue backends (PostgreSQL); zero / "" elsewhere */
  int priority;           /* pool_priority given at insert (claims: lowest first, then seq) */
  char replica[64];       /* replica that claimed it last ("" = never claimed by a replica) */
  long long lease_token;  /* fencing token: incremented by every claim */
  double lease_expires_s; /* unix time (s) the current claim's lease runs out */
} store_run;

/* A filtered listing (store_query). Every condition given must hold. */
#define STORE_FILTER_LABELS 8
typedef struct store_filter {
  unsigned state_mask;    /* runs whose state bit (1 << state) is set */
  long long before;       /* seq < before (the page cursor); 0 = from the newest */
  const char *name;       /* a substring of the name, ASCII case-insensitive; NULL = any */
  double created_after_s; /* created strictly after (unix s); 0 = any */
  int nlabels;
  /* labels[k] must be present; with a non-NULL value, equal to it. Keys are
   * [A-Za-z0-9][A-Za-z0-9._/-]* (server/runs_meta.h checks them). */
  const char *label_keys[STORE_FILTER_LABELS];
  const char *label_values[STORE_FILTER_LABELS];
} store_filter;

/* A token for store_transition_fenced: the run's lease must have expired (the run is taken
 * away from a worker presumed dead; its token is bumped so its late writes are fenced). */
#define STORE_TOKEN_EXPIRED (-1LL)

typedef struct store_event {
  long long seq; /* 1, 2, ... per run: the SSE event id */
  char type[24]; /* queued, running, progress, warning, requeued, succeeded, failed, cancelled */
  char *data;    /* JSON text (owned) */
} store_event;

typedef struct store store;

/* A compressed piece of a run's trajectory (shared stores): rows t0_s..t1_s. */
typedef struct store_chunk {
  int idx;
  double t0_s, t1_s;
  long raw_len; /* bytes once decompressed */
  void *data;   /* compressed bytes (owned) */
  size_t len;
} store_chunk;

/* A batch (api/batch.h): its definition and state. Its runs are ordinary runs; the batch
 * keeps, per run index, the run id, the run's final state and the metrics extracted from
 * its result (a small JSON object), so tables and statistics never re-read summaries.
 * Batch states: running (runs are planned or pending), succeeded (every run ended, some
 * may have failed), cancelled. */
typedef struct store_batch {
  char id[STORE_ID_LEN];
  long long seq; /* insertion order, the list cursor */
  run_state state;
  char name[96];
  char kind[16];                /* sweep, monte_carlo, search */
  double created_s, finished_s; /* unix time (s); 0 = not yet */
  int n_runs;                   /* runs at most (a search: its budget) */
  char *definition;             /* the batch JSON as submitted (owned; NULL when not loaded) */
} store_batch;

typedef struct store_batch_run {
  int idx;                   /* run index in the batch, 0.. */
  char run_id[STORE_ID_LEN]; /* the ordinary run */
  run_state state;           /* queued until the run ended, then its final state */
  double wall_s;             /* the run's wall time (s), 0 until it ended */
  char *metrics;             /* JSON object {metric: number} (owned; NULL until it ended) */
} store_batch_run;

typedef struct store_type {
  const char *name;
  /* location: a directory for sqlite. err gets a message on failure. */
  int (*open)(const char *location, store **out, char *err, size_t errlen);
  void (*close)(store *s);
  /* Inserts r (state queued) with its first event. STORE_CONFLICT if the id or the
   * idempotency key exists. */
  int (*insert)(store *s, const store_run *r, const char *ev_type, const char *ev_data);
  /* full: also load scenario and result text. */
  int (*get)(store *s, const char *id, int full, store_run *out);
  int (*find_idem)(store *s, const char *key, store_run *out);
  /* Runs with seq < before (0 = from the newest), newest first, whose state bit is in
   * state_mask (bit 1 << state); at most max; *n filled; *more 1 if more exist. */
  int (*list)(store *s, unsigned state_mask, long long before, int max, store_run *out, int *n,
              int *more);
  /* Conditional transition from state `from` to `to`, setting the time fields, the
   * error/result text (NULL = unchanged) and appending an event, atomically.
   * STORE_CONFLICT if the run is not in state `from`. to == RUN_RUNNING increments
   * attempts and sets started_s; terminal states set finished_s. */
  int (*transition)(store *s, const char *id, run_state from, run_state to, double now_s,
                    const char *result, const char *error, const char *ev_type,
                    const char *ev_data);
  int (*set_progress)(store *s, const char *id, double fraction, double sim_t_s);
  int (*set_cancel_requested)(store *s, const char *id);
  /* Appends an event; *seq (may be NULL) gets its id. */
  int (*append_event)(store *s, const char *id, const char *type, const char *data, long long *seq);
  /* Events with seq > after, in order, at most max. */
  int (*events)(store *s, const char *id, long long after, int max, store_event *out, int *n);
  /* Number of runs in each state. */
  int (*count)(store *s, long counts[RUN_STATE_COUNT]);
  /* Ids of runs in the given state, oldest first, at most max. */
  int (*ids_in_state)(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n);
  /* Deletes terminal runs finished before before_s; *n gets how many. ids (up to max)
   * are returned so the caller can delete their files. */
  int (*purge)(store *s, double before_s, char (*ids)[STORE_ID_LEN], int max, int *n);
  /* Runs matching f, newest first, at most max; *n filled; *more 1 if more exist. May be
   * NULL: store_query then filters the pages of list() itself. */
  int (*query)(store *s, const store_filter *f, int max, store_run *out, int *n, int *more);
  /* Sets labels (JSON object text) and note, compare-and-set: only while the stored labels
   * text equals old_labels (NULL or "{}" = none stored), else STORE_CONFLICT. note NULL =
   * unchanged, "" = cleared. STORE_NOTFOUND if no such run. insert() stores r->labels and
   * r->note too. */
  int (*set_meta)(store *s, const char *id, const char *old_labels, const char *labels,
                  const char *note);

  /* ---- the shared queue (NULL in backends without one: sqlite) ----
   * Claims the queued run of lowest priority value, oldest first (SELECT ... FOR UPDATE
   * SKIP LOCKED): running, attempts + 1, started = now_s, replica, lease owner, lease until
   * now_s + lease_s, lease_token + 1. *out (full) gets the claimed run. STORE_NOTFOUND when
   * nothing is queued. */
  int (*claim)(store *s, const char *replica, const char *owner, double now_s, double lease_s,
               store_run *out);
  /* store_transition, but a running run's lease token must be token (token > 0), or its
   * lease must have expired by now_s (STORE_TOKEN_EXPIRED; the token is bumped); 0 = no
   * condition. STORE_FENCED when the token does not hold. */
  int (*transition_fenced)(store *s, const char *id, run_state from, run_state to, double now_s,
                           const char *result, const char *error, const char *ev_type,
                           const char *ev_data, long long token);
  /* Appends an event if token is the running run's (0 = unconditional). */
  int (*append_event_fenced)(store *s, const char *id, const char *type, const char *data,
                             long long token, long long *seq);
  /* Extends the lease of a running run to now_s + lease_s and, when fraction >= 0, sets
   * the progress; *cancel (may be NULL) gets cancel_requested. STORE_FENCED when token is
   * no longer the run's or the run is no longer running. */
  int (*renew)(store *s, const char *id, long long token, double now_s, double lease_s,
               double fraction, double sim_t_s, int *cancel);
  /* Ids of running runs whose lease ran out before now_s, oldest first, at most max. */
  int (*expired)(store *s, double now_s, char (*ids)[STORE_ID_LEN], int max, int *n);
  /* Trajectory chunks (opaque compressed bytes; server/traj_db.c): put one (fenced by
   * token like the events), delete every chunk of a run (fenced), read up to max chunks
   * with index >= from, in order (*out: data owned by the caller, free with
   * store_chunks_clear). */
  int (*chunk_put)(store *s, const char *id, long long token, int idx, double t0_s, double t1_s,
                   long raw_len, const void *data, size_t len);
  int (*chunk_clear)(store *s, const char *id, long long token);
  int (*chunks)(store *s, const char *id, int from, int max, store_chunk *out, int *n);
  /* 0 when the database answers. */
  int (*ping)(store *s);
  /* The feeder lease of batch id (shared stores: one replica feeds a batch): taken or
   * renewed by owner until now_s + lease_s when it is free, expired or owner's already
   * (STORE_OK), else STORE_CONFLICT; *state gets the batch's state either way. */
  int (*batch_lease)(store *s, const char *id, const char *owner, double now_s, double lease_s,
                     run_state *state);
  /* Batches. Inserts b (STORE_CONFLICT on a duplicate id). */
  int (*batch_insert)(store *s, const store_batch *b);
  /* full: also load the definition. */
  int (*batch_get)(store *s, const char *id, int full, store_batch *out);
  /* Batches with seq < before (0 = from the newest), newest first, at most max. */
  int (*batch_list)(store *s, long long before, int max, store_batch *out, int *n, int *more);
  /* Sets the state (a terminal state sets finished_s = now_s). */
  int (*batch_set_state)(store *s, const char *id, run_state st, double now_s);
  /* Ids of batches in a state, oldest first, at most max. */
  int (*batch_ids_in_state)(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n);
  /* Inserts or replaces the row of run r->idx of batch id. */
  int (*batch_run_put)(store *s, const char *id, const store_batch_run *r);
  /* Every run row of batch id, by index: *out is a new array of *n rows (free with
   * store_batch_runs_free). */
  int (*batch_runs)(store *s, const char *id, store_batch_run **out, int *n);
} store_type;

struct store {
  const store_type *type;
};

extern const store_type store_sqlite_type;
extern const store_type store_pg_type;

/* Backend by name ("sqlite", "postgres"), NULL if unknown. */
const store_type *store_type_by_name(const char *name);
/* The backend of a --store value: "postgres://..." / "postgresql://..." is PostgreSQL (the
 * value is the libpq connection URL), anything else a SQLite data directory. */
const store_type *store_type_for_location(const char *location);
/* 1 when the backend is a shared queue (several replicas claim from it). */
int store_shared(const store *s);

int store_open(const store_type *t, const char *location, store **out, char *err, size_t errlen);
void store_close(store *s);
int store_insert(store *s, const store_run *r, const char *ev_type, const char *ev_data);
int store_get(store *s, const char *id, int full, store_run *out);
int store_find_idem(store *s, const char *key, store_run *out);
int store_list(store *s, unsigned state_mask, long long before, int max, store_run *out, int *n,
               int *more);
int store_transition(store *s, const char *id, run_state from, run_state to, double now_s,
                     const char *result, const char *error, const char *ev_type,
                     const char *ev_data);
int store_set_progress(store *s, const char *id, double fraction, double sim_t_s);
int store_set_cancel_requested(store *s, const char *id);
int store_append_event(store *s, const char *id, const char *type, const char *data,
                       long long *seq);
int store_events(store *s, const char *id, long long after, int max, store_event *out, int *n);
int store_count(store *s, long counts[RUN_STATE_COUNT]);
int store_ids_in_state(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n);
int store_purge(store *s, double before_s, char (*ids)[STORE_ID_LEN], int max, int *n);
int store_query(store *s, const store_filter *f, int max, store_run *out, int *n, int *more);
int store_set_meta(store *s, const char *id, const char *old_labels, const char *labels,
                   const char *note);
/* 1 if r matches f (the filter that store_query applies; backends may use it). */
int store_filter_match(const store_filter *f, const store_run *r);

int store_claim(store *s, const char *replica, const char *owner, double now_s, double lease_s,
                store_run *out);
int store_transition_fenced(store *s, const char *id, run_state from, run_state to, double now_s,
                            const char *result, const char *error, const char *ev_type,
                            const char *ev_data, long long token);
int store_append_event_fenced(store *s, const char *id, const char *type, const char *data,
                              long long token, long long *seq);
int store_renew(store *s, const char *id, long long token, double now_s, double lease_s,
                double fraction, double sim_t_s, int *cancel);
int store_expired(store *s, double now_s, char (*ids)[STORE_ID_LEN], int max, int *n);
int store_chunk_put(store *s, const char *id, long long token, int idx, double t0_s, double t1_s,
                    long raw_len, const void *data, size_t len);
int store_chunk_clear(store *s, const char *id, long long token);
int store_chunks(store *s, const char *id, int from, int max, store_chunk *out, int *n);
void store_chunks_clear(store_chunk *c, int n);
int store_ping(store *s);
int store_batch_lease(store *s, const char *id, const char *owner, double now_s, double lease_s,
                      run_state *state);
int store_batch_insert(store *s, const store_batch *b);
int store_batch_get(store *s, const char *id, int full, store_batch *out);
int store_batch_list(store *s, long long before, int max, store_batch *out, int *n, int *more);
int store_batch_set_state(store *s, const char *id, run_state st, double now_s);
int store_batch_ids_in_state(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n);
int store_batch_run_put(store *s, const char *id, const store_batch_run *r);
int store_batch_runs(store *s, const char *id, store_batch_run **out, int *n);
void store_batch_clear(store_batch *b);
void store_batch_runs_free(store_batch_run *r, int n);

/* Frees the owned strings of a run / of n events (the structs themselves are the
 * caller's). */
void store_run_clear(store_run *r);
void store_events_clear(store_event *ev, int n);

#endif
