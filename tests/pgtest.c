/* tests/pgtest.c - a throwaway PostgreSQL server for the tests (see pgtest.h). */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/pgtest.h"

#include <arpa/inet.h>
#include <glob.h>
#include <netinet/in.h>
#include <pwd.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static int sh(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static int sh(const char *fmt, ...) {
  char cmd[2048];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(cmd, sizeof cmd, fmt, ap);
  va_end(ap);
  int rc = system(cmd);
  if (rc != 0) fprintf(stderr, "pgtest: '%s' failed (%d)\n", cmd, rc);
  return rc == 0 ? 0 : -1;
}

int pgtest_free_port(void) {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  struct sockaddr_in a;
  memset(&a, 0, sizeof a);
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = -1;
  if (bind(fd, (struct sockaddr *)&a, sizeof a) == 0 &&
      getsockname(fd, (struct sockaddr *)&a, &len) == 0)
    port = ntohs(a.sin_port);
  close(fd);
  return port;
}

/* "runuser -u USER -- " when the server must not run as the current (root) user. */
static void as_user(const pgtest *p, char *out, size_t len) {
  if (p->user[0])
    snprintf(out, len, "runuser -u %s -- ", p->user);
  else
    out[0] = 0;
}

static int pg_start(pgtest *p) {
  char run[64];
  as_user(p, run, sizeof run);
  return sh("%s%s/pg_ctl -D %s/data -l %s/log -w -t 30 -o \"-p %d -k %s -c "
            "listen_addresses=127.0.0.1 -c fsync=off -c synchronous_commit=off "
            "-c full_page_writes=off -c max_connections=200\" start >/dev/null",
            run, p->bin, p->dir, p->dir, p->port, p->dir);
}

int pgtest_start(pgtest *p) {
  memset(p, 0, sizeof *p);
  glob_t g;
  if (glob("/usr/lib/postgresql/*/bin/initdb", 0, NULL, &g) != 0 || g.gl_pathc == 0) {
    fprintf(stderr, "pgtest: no /usr/lib/postgresql/*/bin/initdb (apt-get install postgresql)\n");
    return -1;
  }
  snprintf(p->bin, sizeof p->bin, "%.*s", (int)(strlen(g.gl_pathv[g.gl_pathc - 1]) - 7),
           g.gl_pathv[g.gl_pathc - 1]);
  globfree(&g);
  snprintf(p->dir, sizeof p->dir, "/tmp/aerotether-pg-XXXXXX");
  if (!mkdtemp(p->dir)) return -1;
  if (geteuid() == 0) {
    const char *users[] = {"postgres", "nobody"};
    for (int i = 0; i < 2 && !p->user[0]; i++)
      if (getpwnam(users[i])) snprintf(p->user, sizeof p->user, "%s", users[i]);
    if (!p->user[0] || sh("chown %s %s && chmod 700 %s", p->user, p->dir, p->dir)) return -1;
  }
  p->port = pgtest_free_port();
  char run[64];
  as_user(p, run, sizeof run);
  if (p->port <= 0 ||
      sh("%s%s/initdb -D %s/data -A trust -U aerotether -E UTF8 --no-sync >%s/initdb.log 2>&1", run,
         p->bin, p->dir, p->dir) ||
      pg_start(p) ||
      sh("%s%s/createdb -h %s -p %d -U aerotether aerotether", run, p->bin, p->dir, p->port)) {
    sh("cat %s/initdb.log %s/log >&2 2>/dev/null; true", p->dir, p->dir);
    pgtest_stop(p);
    return -1;
  }
  snprintf(p->url, sizeof p->url, "postgresql://aerotether@127.0.0.1:%d/aerotether", p->port);
  return 0;
}

int pgtest_pause(pgtest *p, int immediate) {
  char run[64];
  as_user(p, run, sizeof run);
  return sh("%s%s/pg_ctl -D %s/data -m %s -w stop >/dev/null", run, p->bin, p->dir,
            immediate ? "immediate" : "fast");
}

int pgtest_resume(pgtest *p) {
  return pg_start(p);
}

int pgtest_restart(pgtest *p) {
  return pgtest_pause(p, 1) || pgtest_resume(p) ? -1 : 0;
}

void pgtest_stop(pgtest *p) {
  if (!p->dir[0]) return;
  char run[64];
  as_user(p, run, sizeof run);
  char pid[200];
  snprintf(pid, sizeof pid, "%s/data/postmaster.pid", p->dir);
  if (access(pid, F_OK) == 0)
    sh("%s%s/pg_ctl -D %s/data -m immediate -w stop >/dev/null", run, p->bin, p->dir);
  sh("rm -rf %s", p->dir);
  p->dir[0] = 0;
}
