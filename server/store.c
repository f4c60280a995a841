/* server/store.c - backend dispatch and the run-state name table. */
#include "server/store.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

const char *const run_state_names[RUN_STATE_COUNT] = {"queued", "running", "succeeded", "failed",
                                                      "cancelled"};

int run_state_from_name(const char *name) {
  for (int i = 0; i < RUN_STATE_COUNT; i++)
    if (strcmp(name, run_state_names[i]) == 0) return i;
  return -1;
}

static const store_type *const store_types[] = {&store_sqlite_type, &store_pg_type};

const store_type *store_type_by_name(const char *name) {
  for (size_t i = 0; i < sizeof store_types / sizeof store_types[0]; i++)
    if (strcmp(store_types[i]->name, name) == 0) return store_types[i];
  return NULL;
}

const store_type *store_type_for_location(const char *location) {
  if (location &&
      (strncmp(location, "postgres://", 11) == 0 || strncmp(location, "postgresql://", 13) == 0))
    return &store_pg_type;
  return &store_sqlite_type;
}

int store_shared(const store *s) {
  return s && s->type->claim != NULL;
}

int store_open(const store_type *t, const char *location, store **out, char *err, size_t errlen) {
  return t->open(location, out, err, errlen);
}
void store_close(store *s) {
  if (s) s->type->close(s);
}
int store_insert(store *s, const store_run *r, const char *ev_type, const char *ev_data) {
  return s->type->insert(s, r, ev_type, ev_data);
}
int store_get(store *s, const char *id, int full, store_run *out) {
  return s->type->get(s, id, full, out);
}
int store_find_idem(store *s, const char *key, store_run *out) {
  return s->type->find_idem(s, key, out);
}
int store_list(store *s, unsigned state_mask, long long before, int max, store_run *out, int *n,
               int *more) {
  return s->type->list(s, state_mask, before, max, out, n, more);
}
int store_transition(store *s, const char *id, run_state from, run_state to, double now_s,
                     const char *result, const char *error, const char *ev_type,
                     const char *ev_data) {
  return s->type->transition(s, id, from, to, now_s, result, error, ev_type, ev_data);
}
int store_set_progress(store *s, const char *id, double fraction, double sim_t_s) {
  return s->type->set_progress(s, id, fraction, sim_t_s);
}
int store_set_cancel_requested(store *s, const char *id) {
  return s->type->set_cancel_requested(s, id);
}
int store_append_event(store *s, const char *id, const char *type, const char *data,
                       long long *seq) {
  return s->type->append_event(s, id, type, data, seq);
}
int store_events(store *s, const char *id, long long after, int max, store_event *out, int *n) {
  return s->type->events(s, id, after, max, out, n);
}
int store_count(store *s, long counts[RUN_STATE_COUNT]) {
  return s->type->count(s, counts);
}
int store_ids_in_state(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n) {
  return s->type->ids_in_state(s, st, ids, max, n);
}
int store_purge(store *s, double before_s, char (*ids)[STORE_ID_LEN], int max, int *n) {
  return s->type->purge(s, before_s, ids, max, n);
}

int store_claim(store *s, const char *replica, const char *owner, double now_s, double lease_s,
                store_run *out) {
  return s->type->claim ? s->type->claim(s, replica, owner, now_s, lease_s, out) : STORE_EIO;
}
int store_transition_fenced(store *s, const char *id, run_state from, run_state to, double now_s,
                            const char *result, const char *error, const char *ev_type,
                            const char *ev_data, long long token) {
  if (s->type->transition_fenced)
    return s->type->transition_fenced(s, id, from, to, now_s, result, error, ev_type, ev_data,
                                      token);
  return token ? STORE_EIO
               : s->type->transition(s, id, from, to, now_s, result, error, ev_type, ev_data);
}
int store_append_event_fenced(store *s, const char *id, const char *type, const char *data,
                              long long token, long long *seq) {
  if (s->type->append_event_fenced)
    return s->type->append_event_fenced(s, id, type, data, token, seq);
  return token ? STORE_EIO : s->type->append_event(s, id, type, data, seq);
}
int store_renew(store *s, const char *id, long long token, double now_s, double lease_s,
                double fraction, double sim_t_s, int *cancel) {
  return s->type->renew ? s->type->renew(s, id, token, now_s, lease_s, fraction, sim_t_s, cancel)
                        : STORE_EIO;
}
int store_expired(store *s, double now_s, char (*ids)[STORE_ID_LEN], int max, int *n) {
  *n = 0;
  return s->type->expired ? s->type->expired(s, now_s, ids, max, n) : STORE_OK;
}
int store_chunk_put(store *s, const char *id, long long token, int idx, double t0_s, double t1_s,
                    long raw_len, const void *data, size_t len) {
  return s->type->chunk_put ? s->type->chunk_put(s, id, token, idx, t0_s, t1_s, raw_len, data, len)
                            : STORE_EIO;
}
int store_chunk_clear(store *s, const char *id, long long token) {
  return s->type->chunk_clear ? s->type->chunk_clear(s, id, token) : STORE_EIO;
}
int store_chunks(store *s, const char *id, int from, int max, store_chunk *out, int *n) {
  *n = 0;
  return s->type->chunks ? s->type->chunks(s, id, from, max, out, n) : STORE_NOTFOUND;
}
void store_chunks_clear(store_chunk *c, int n) {
  for (int i = 0; i < n; i++) {
    free(c[i].data);
    c[i].data = NULL;
  }
}
int store_batch_lease(store *s, const char *id, const char *owner, double now_s, double lease_s,
                      run_state *state) {
  if (!s->type->batch_lease) return STORE_OK; /* one process: its batches are its own */
  return s->type->batch_lease(s, id, owner, now_s, lease_s, state);
}
int store_ping(store *s) {
  return s->type->ping ? s->type->ping(s) : 0;
}

int store_batch_insert(store *s, const store_batch *b) {
  return s->type->batch_insert(s, b);
}
int store_batch_get(store *s, const char *id, int full, store_batch *out) {
  return s->type->batch_get(s, id, full, out);
}
int store_batch_list(store *s, long long before, int max, store_batch *out, int *n, int *more) {
  return s->type->batch_list(s, before, max, out, n, more);
}
int store_batch_set_state(store *s, const char *id, run_state st, double now_s) {
  return s->type->batch_set_state(s, id, st, now_s);
}
int store_batch_ids_in_state(store *s, run_state st, char (*ids)[STORE_ID_LEN], int max, int *n) {
  return s->type->batch_ids_in_state(s, st, ids, max, n);
}
int store_batch_run_put(store *s, const char *id, const store_batch_run *r) {
  return s->type->batch_run_put(s, id, r);
}
int store_batch_runs(store *s, const char *id, store_batch_run **out, int *n) {
  return s->type->batch_runs(s, id, out, n);
}

void store_batch_clear(store_batch *b) {
  if (!b) return;
  free(b->definition);
  b->definition = NULL;
}

void store_batch_runs_free(store_batch_run *r, int n) {
  for (int i = 0; r && i < n; i++)
    free(r[i].metrics);
  free(r);
}

void store_run_clear(store_run *r) {
  if (!r) return;
  free(r->scenario);
  free(r->result);
  free(r->error);
  free(r->labels);
  free(r->note);
  r->scenario = r->result = r->error = r->labels = r->note = NULL;
}

void store_events_clear(store_event *ev, int n) {
  for (int i = 0; i < n; i++) {
    free(ev[i].data);
    ev[i].data = NULL;
  }
}

/* ASCII case-insensitive substring test. */
static int contains_ci(const char *hay, const char *needle) {
  size_t n = strlen(needle);
  for (const char *p = hay; *p; p++) {
    size_t i = 0;
    while (i < n && p[i] && tolower((unsigned char)p[i]) == tolower((unsigned char)needle[i]))
      i++;
    if (i == n) return 1;
  }
  return n == 0;
}

int store_filter_match(const store_filter *f, const store_run *r) {
  if (!(f->state_mask & (1u << r->state))) return 0;
  if (f->before > 0 && r->seq >= f->before) return 0;
  if (f->name && !contains_ci(r->name, f->name)) return 0;
  if (f->created_after_s > 0 && !(r->created_s > f->created_after_s)) return 0;
  if (f->nlabels == 0) return 1;
  cJSON *l = r->labels ? cJSON_Parse(r->labels) : NULL;
  int ok = 1;
  for (int i = 0; i < f->nlabels && ok; i++) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(l, f->label_keys[i]);
    ok = cJSON_IsString(v) &&
         (!f->label_values[i] || strcmp(v->valuestring, f->label_values[i]) == 0);
  }
  cJSON_Delete(l);
  return ok;
}

/* store_query for a backend without its own: pages through list() and filters here. */
static int query_by_list(store *s, const store_filter *f, int max, store_run *out, int *n,
                         int *more) {
  enum { PAGE = 64 };
  store_run page[PAGE];
  long long before = f->before;
  *n = 0;
  *more = 0;
  for (;;) {
    int got = 0, page_more = 0;
    int rc = s->type->list(s, f->state_mask, before, PAGE, page, &got, &page_more);
    if (rc != STORE_OK) return rc;
    for (int i = 0; i < got; i++) {
      if (*more || !store_filter_match(f, &page[i])) {
        store_run_clear(&page[i]);
      } else if (*n == max) {
        *more = 1;
        store_run_clear(&page[i]);
      } else {
        out[(*n)++] = page[i];
      }
    }
    if (*more || !page_more || got == 0) return STORE_OK;
    before = page[got - 1].seq;
  }
}

int store_query(store *s, const store_filter *f, int max, store_run *out, int *n, int *more) {
  if (s->type->query) return s->type->query(s, f, max, out, n, more);
  return query_by_list(s, f, max, out, n, more);
}

int store_set_meta(store *s, const char *id, const char *old_labels, const char *labels,
                   const char *note) {
  if (!s->type->set_meta) return STORE_EIO;
  return s->type->set_meta(s, id, old_labels, labels, note);
}
