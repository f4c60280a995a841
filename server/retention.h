/* server/retention.h - deletion of finished runs past --retention-days. Called at start-up
 * (server/serve.c) and after each submission (server/http.c), at most once an hour. */
#ifndef SERVER_RETENTION_H
#define SERVER_RETENTION_H

#include "server/http.h"

/* Deletes finished runs past the retention (no-op when retention_days is 0). */
void server_purge(server *s);

#endif
