/* server/guard.h - per-request deadlines and connection headroom (slowloris defence).
 *
 * libmicrohttpd's connection timeout is an idle timeout: a client that trickles one byte
 * every few seconds keeps a connection forever. The guard tracks every connection's phase
 * (waiting for the request headers, receiving the body, answering) and its start, and a
 * reaper thread shuts down (shutdown(2) on the socket; libmicrohttpd then closes it):
 *  - a connection whose request headers (from accept, or from the end of the previous
 *    request on a keep-alive connection) take longer than headers_s;
 *  - a request whose body takes longer than body_s;
 *  - when the open connections pass the soft limit (the hard limit minus the headroom),
 *    the oldest connections still waiting for headers or a body for more than
 *    pressure_grace_s, until they are back under it: a flood of slow clients cannot
 *    hold the last connections that /healthz and status requests need.
 * Responses (event streams, renders, downloads) have no deadline here.
 */
#ifndef SERVER_GUARD_H
#define SERVER_GUARD_H

typedef struct guard_config {
  double headers_s;         /* request line and headers must arrive within this (s) */
  double body_s;            /* the request body must arrive within this (s) */
  unsigned max_connections; /* libmicrohttpd's hard connection limit */
  unsigned headroom;        /* connections kept free for fast requests */
  double pressure_grace_s;  /* under pressure, slow requests older than this are dropped (s) */
} guard_config;

typedef enum { GUARD_HEADERS, GUARD_BODY, GUARD_RESPONSE } guard_phase;

typedef struct guard_stats {
  int open;                      /* connections open now */
  unsigned long long dropped[3]; /* shut down: headers deadline, body deadline, pressure */
} guard_stats;

typedef struct guard guard;

guard *guard_create(const guard_config *cfg);
void guard_free(guard *g); /* stops the reaper */

/* libmicrohttpd's connection notifications (MHD_OPTION_NOTIFY_CONNECTION): opened with its
 * socket (fills *ctx), closed (frees *ctx; called before the socket is closed). */
void guard_opened(guard *g, int fd, void **ctx);
void guard_closed(guard *g, void **ctx);
/* The connection (ctx from MHD_CONNECTION_INFO_SOCKET_CONTEXT) enters phase now. */
void guard_set_phase(guard *g, void *ctx, guard_phase phase);
void guard_get_stats(guard *g, guard_stats *out);

#endif
