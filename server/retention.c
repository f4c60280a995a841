/* server/retention.c - see server/retention.h. Its own module so that server/http.c
 * (which calls it after a submission) does not call into server/serve.c, which starts
 * server/http.c: the two files no longer depend on each other. */
#include "server/retention.h"

#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

#include "api/traj_index.h"
#include "server/log.h"

void server_purge(server *s) {
  if (s->cfg.retention_days <= 0) return;
  double now = jobs_now();
  pthread_mutex_lock(&s->maint_mu);
  int due = now - s->last_purge_s > 3600.0;
  if (due) s->last_purge_s = now;
  pthread_mutex_unlock(&s->maint_mu);
  if (!due) return;
  enum { MAX = 1024 };
  char(*ids)[STORE_ID_LEN] = malloc(MAX * sizeof *ids);
  if (!ids) return;
  int n = 0;
  if (store_purge(s->st, now - s->cfg.retention_days * 86400.0, ids, MAX, &n) == STORE_OK) {
    for (int i = 0; i < n && i < MAX; i++) {
      char path[4200];
      snprintf(path, sizeof path, "%s/runs/%s.csv", s->data_dir, ids[i]);
      unlink(path);
      api_traj_index_remove(path);
      rhttp_cache_forget(s->render, ids[i]);
    }
    if (n)
      SRV_LOG(INFO, "retention: deleted %d run(s) older than %g days", n, s->cfg.retention_days);
  }
  free(ids);
}
