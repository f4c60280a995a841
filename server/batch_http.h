/* server/batch_http.h - the /v1/batches routes (server/http.c hands them over here).
 *
 *   POST /v1/batches                     submit (202 + Location; 400 problem+json with the
 *                                        pointers of every error)
 *   GET  /v1/batches                     newest first (?limit=, ?before=)
 *   GET  /v1/batches/{id}                progress: runs done/failed/total, ETA
 *   POST /v1/batches/{id}:cancel         no more runs; queued and running runs cancelled
 *   GET  /v1/batches/{id}/table          JSON (?format=csv, or .../table.csv: CSV)
 *   GET  /v1/batches/{id}/stats          Monte Carlo percentiles and CDFs; search best/history
 *   GET  /v1/batches/{id}/events         SSE: "progress" events, then "finished"
 *   GET  /v1/batches/{id}/heatmap.png    ?metric=&x=&y= (axis names or indices)
 *   GET  /v1/batches/{id}/line.png       ?metric=&axis=
 */
#ifndef SERVER_BATCH_HTTP_H
#define SERVER_BATCH_HTTP_H

#include <microhttpd.h>
#include <stddef.h>

#include "api/scenario.h"
#include "server/batch.h"

typedef struct bhttp bhttp;

bhttp *bhttp_create(batch_mgr *m);
/* Ends every batch stream (before MHD_stop_daemon). */
void bhttp_shutdown(bhttp *h);
void bhttp_free(bhttp *h);

/* What http.c sends: a ready response (resp, code), or a problem (slug != NULL). */
typedef struct bhttp_out {
  unsigned code;
  struct MHD_Response *resp;
  const char *slug, *title;
  char detail[320];
  api_errors *errs; /* owned (free()), may be NULL */
  const char *err_key;
} bhttp_out;

/* 1 when url is a batch route. */
int bhttp_match(const char *url);
/* Handles a batch request: post = 1 for POST (else GET/HEAD). */
void bhttp_handle(bhttp *h, struct MHD_Connection *c, int post, const char *url, const char *body,
                  size_t len, bhttp_out *out);

#endif
