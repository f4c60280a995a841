/* server/serve.h - the HTTP service: `aerotether serve`, and an in-process handle for tests.
 *
 * server_start() opens the store under data_dir, re-queues unfinished runs, starts the
 * worker threads and the HTTP daemon (its own polling threads), and returns; port 0
 * binds a free port (server_port tells which). server_stop() stops accepting, asks
 * running runs to stop (they go back to queued, so the next start on the same data
 * directory runs them again), ends the event streams and frees everything.
 */
#ifndef SERVER_SERVE_H
#define SERVER_SERVE_H

#include "server/config.h"

typedef struct server server;

/* Returns 0, or -1 with err filled. */
int server_start(const server_config *cfg, server **out, char *err, size_t errlen);
int server_port(const server *s);
void server_stop(server *s);

/* `aerotether serve [options]`: argv[0] is "serve". Runs until SIGINT/SIGTERM.
 * Returns the process exit status (0, 2 = usage, 1 = could not start). */
int server_serve_main(int argc, char **argv);

#endif
