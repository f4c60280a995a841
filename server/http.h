/* server/http.h - the HTTP layer (routes, limits, errors) and the server object it serves.
 * Internal to server/; the public entry points are in server/serve.h (which this header does
 * not include: both take the configuration from server/config.h). */
#ifndef SERVER_HTTP_H
#define SERVER_HTTP_H

#include <microhttpd.h>
#include <pthread.h>
#include <stdatomic.h>

#include "api/provenance.h"
#include "server/batch.h"
#include "server/guard.h"
#include "server/jobs.h"
#include "server/limits.h"
#include "server/metrics.h"
#include "server/render_http.h"
#include "server/config.h"
#include "server/sse.h"
#include "server/store.h"

typedef struct server server; /* also in serve.h (C11 allows the repeat) */

struct server {
  server_config cfg; /* strings below are owned copies */
  char *bind, *data_dir, *api_dir, *static_dir, *token, *cors_origins, *allowed_hosts;
  store *st;
  sse_hub *hub;
  metrics *m;
  task_pool *pool; /* runs, renders and analyses (server/pool.h) */
  server_limits limits;
  jobs *jobs;
  rhttp_pool *render;
  batch_mgr *batch;      /* server/batch.c */
  struct bhttp *batches; /* server/batch_http.c */
  struct MHD_Daemon *d;
  guard *guard;          /* per-request deadlines, connection headroom */
  atomic_int big_parses; /* bodies over 64 KiB being parsed now */
  int port;
  int stopping;
  pthread_mutex_t maint_mu;
  double last_purge_s;
};

/* Starts the MHD daemon on s->cfg; fills s->d and s->port. */
int http_start(server *s, char *err, size_t errlen);

/* Room for a new run of about need_bytes under --data-quota-mb (purging the oldest finished
 * runs first with --quota-purge): 0 when it fits (or there is no quota), -1 when not;
 * *used_bytes gets the data directory's usage. */
int server_quota_room(server *s, double need_bytes, double *used_bytes);

/* SHA-256 of a byte string, as "sha256:<64 hex>" (api_scenario_hash). */
void http_hash(const char *data, size_t len, char out[API_HASH_LEN]);

#endif
