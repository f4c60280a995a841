/* server/sse.h - Server-Sent Events streams of run events, one suspended connection each.
 *
 * DESIGN
 * Events live in the store (store_append_event), so a stream is just a cursor: the
 * last event id sent. Each stream is an MHD response whose content reader sends the
 * events after the cursor; when there are none it suspends its connection (no thread
 * waits). Publishers (workers, cancel handlers) call sse_hub_notify(run id) after
 * appending, which resumes the suspended streams of that run; a heartbeat thread
 * resumes every stream each heartbeat_s so it can send a comment line (keeps proxies
 * and clients from timing out and lets MHD notice closed sockets). The stream ends
 * after a terminal event (succeeded, failed, cancelled) or at shutdown.
 *
 * Locking: the hub mutex guards the list of streams and each stream's
 * suspended/dirty flags; MHD_suspend_connection is called only from the content
 * reader with the mutex held, MHD_resume_connection only on streams marked suspended,
 * so a notification can never be lost between "no events" and "suspend".
 */
#ifndef SERVER_SSE_H
#define SERVER_SSE_H

#include <microhttpd.h>

#include "server/store.h"

typedef struct sse_hub sse_hub;

sse_hub *sse_hub_create(store *st, double heartbeat_s);
/* Ends every stream (resumes them; they finish on their next read) and waits up to
 * ~2 s for the reads; call before MHD_stop_daemon. */
void sse_hub_shutdown(sse_hub *h);
void sse_hub_free(sse_hub *h);

/* Wakes the streams of run id. Any thread. */
void sse_hub_notify(sse_hub *h, const char *id);
/* Wakes every stream (each looks for new events in the store): with a shared store, events
 * written by other replicas arrive without a local notification. Any thread. */
void sse_hub_notify_all(sse_hub *h);
int sse_hub_clients(sse_hub *h);

/* A stream response for run id starting after event last_id (0 = from the start).
 * Headers are set; the caller queues it. NULL on allocation failure. */
struct MHD_Response *sse_response(sse_hub *h, struct MHD_Connection *conn, const char *id,
                                  long long last_id);

/* True when an event type ends a run's stream. */
int sse_event_is_terminal(const char *type);

#endif
