/* tests/pgtest.h - a throwaway PostgreSQL server for the tests.
 *
 * pgtest_start() runs Debian's initdb and pg_ctl (/usr/lib/postgresql/<version>/bin) on a
 * new directory under /tmp, listening on 127.0.0.1 on a free port (and a Unix socket in the
 * same directory), trust authentication, fsync off (the tests measure behaviour, not
 * durability of the host's disk). As root the server runs as the "postgres" user (or
 * "nobody") through runuser, since PostgreSQL refuses to run as root. pgtest_stop() stops it
 * (immediate mode) and removes the directory. pgtest_restart() is pg_ctl restart (the
 * database-restart tests).
 */
#ifndef TESTS_PGTEST_H
#define TESTS_PGTEST_H

typedef struct pgtest {
  char dir[128]; /* the temporary directory (data/, the log, the socket) */
  char bin[128]; /* the PostgreSQL bin directory */
  char user[32]; /* the user the server runs as ("" = the current one) */
  int port;
  char url[256]; /* postgresql://aerotether@127.0.0.1:<port>/aerotether */
} pgtest;

/* 0 when the server accepts connections; -1 (message on stderr) otherwise. */
int pgtest_start(pgtest *p);
/* pg_ctl stop -m immediate, then start again on the same port; 0 or -1. */
int pgtest_restart(pgtest *p);
/* pg_ctl stop (fast unless immediate) without removing anything; 0 or -1. */
int pgtest_pause(pgtest *p, int immediate);
/* start after pgtest_pause; 0 or -1. */
int pgtest_resume(pgtest *p);
void pgtest_stop(pgtest *p);

/* A TCP port on 127.0.0.1 free right now (bound and released), or -1. */
int pgtest_free_port(void);

#endif
