/* server/serve_cli.c - `aerotether serve`: one table of options drives the defaults
 * (server_default_config), the parsing with its bounds, and `serve --help`.
 *
 * A row is {flag, metavar, type, offset in server_config, lo, hi, default, help}; a
 * number's default is `num`, a string's `str`. OPT_FN rows (token file, log level, auth)
 * have a parser of their own. Fields without a flag are set in server_default_config().
 */
#include "server/serve.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "server/log.h"

typedef enum { OPT_INT, OPT_UINT, OPT_LONG, OPT_SIZE, OPT_DOUBLE, OPT_STR, OPT_FN } opt_type;

typedef struct cli_state {
  server_config *cfg;
  char *token; /* owned: read from --token-file */
} cli_state;

typedef struct server_option {
  const char *flag;
  const char *metavar;
  opt_type type;
  size_t offset;   /* of the field in server_config (not OPT_FN) */
  double lo, hi;   /* bounds of a number */
  double num;      /* default of a number */
  const char *str; /* default of a string (NULL = none) */
  const char *help;
  int (*fn)(cli_state *st, const char *flag, const char *val); /* OPT_FN: 0 or -1 (printed) */
} server_option;

static int opt_token_file(cli_state *st, const char *flag, const char *val);
static int opt_log_level(cli_state *st, const char *flag, const char *val);
static int opt_auth(cli_state *st, const char *flag, const char *val);

#define OFF(field) offsetof(server_config, field)
static const server_option options[] = {
    {"--port", "N", OPT_INT, OFF(port), 0, 65535, 8080, NULL, "TCP port; 0 = any free port", NULL},
    {"--bind", "ADDR", OPT_STR, OFF(bind), 0, 0, 0, "127.0.0.1",
     "IPv4 address to listen on; one outside 127.0.0.0/8 needs\n--token-file", NULL},
    {"--data", "DIR", OPT_STR, OFF(data_dir), 0, 0, 0, "./data", "store and trajectory files",
     NULL},
    {"--workers", "N", OPT_INT, OFF(workers), 1, 1024, 2, NULL, "simulation threads", NULL},
    {"--queue", "N", OPT_INT, OFF(queue_max), 1, 1000000, 64, NULL, "queued runs before 429", NULL},
    {"--http-threads", "N", OPT_INT, OFF(http_threads), 1, 256, 4, NULL, "HTTP polling threads",
     NULL},
    {"--token-file", "F", OPT_FN, 0, 0, 0, 0, NULL,
     "require 'Authorization: Bearer <first line of F>'", opt_token_file},
    {"--auth", "LIST", OPT_FN, 0, 0, 0, 0, "write",
     "what the token protects: write, or read,write (every route\nbut /healthz and /readyz)",
     opt_auth},
    {"--cors", "ORIGINS", OPT_STR, OFF(cors_origins), 0, 0, 0, NULL,
     "browser origins allowed to call the API, comma-separated, or '*'", NULL},
    {"--allowed-hosts", "NAMES", OPT_STR, OFF(allowed_hosts), 0, 0, 0, NULL,
     "Host names (host or host:port, comma-separated) served on a\n"
     "bind outside 127.0.0.0/8; other Host headers get 421. Loopback\n"
     "names are always served",
     NULL},
    {"--max-body", "BYTES", OPT_SIZE, OFF(max_body_bytes), 1024, 1073741824.0, 4194304, NULL,
     "body limit of POST /v1/runs", NULL},
    {"--max-sync-body", "BYTES", OPT_SIZE, OFF(max_sync_body_bytes), 1024, 1073741824.0, 1048576,
     NULL, "body limit of /v1/validate, /v1/design, /v1/statics and\n/v1/stability", NULL},
    {"--max-big-parses", "N", OPT_INT, OFF(max_big_parses), 1, 1024, 2, NULL,
     "bodies over 64 KiB parsed at once; more get 503 and Retry-After", NULL},
    {"--max-json-values", "N", OPT_LONG, OFF(max_json_values), 1000, 1e9, 250000, NULL,
     "JSON values in a body, counted before it is parsed (a value costs\n"
     "about 64 bytes of parse tree); more get 413",
     NULL},
    {"--max-connections", "N", OPT_UINT, OFF(max_connections), 1, 1000000, 1024, NULL,
     "open connections", NULL},
    {"--max-per-ip", "N", OPT_UINT, OFF(max_per_ip), 0, 1000000, 64, NULL,
     "open connections per client address; 0 = no limit", NULL},
    {"--headroom", "N", OPT_UINT, OFF(headroom), 0, 1000000, 64, NULL,
     "connections kept for fast requests: past max-connections - N\n"
     "open, the oldest slow to send their request (> 1 s) are closed",
     NULL},
    {"--timeout", "S", OPT_UINT, OFF(timeout_s), 1, 86400, 60, NULL, "idle connection timeout (s)",
     NULL},
    {"--headers-timeout", "S", OPT_DOUBLE, OFF(headers_timeout_s), 0.1, 3600, 10, NULL,
     "a request's line and headers must arrive within S s", NULL},
    {"--body-timeout", "S", OPT_DOUBLE, OFF(body_timeout_s), 0.1, 86400, 30, NULL,
     "a request's body must arrive within S s", NULL},
    {"--max-nodes", "N", OPT_LONG, OFF(max_nodes), 1, 100000000, 20000, NULL, "nodes per scenario",
     NULL},
    {"--max-steps", "N", OPT_DOUBLE, OFF(max_steps), 1, 1e300, 2e8, NULL,
     "integration steps per scenario", NULL},
    {"--max-attempts", "N", OPT_INT, OFF(max_attempts), 1, 1000, 3, NULL,
     "restarts before an interrupted run is failed", NULL},
    {"--heartbeat", "S", OPT_DOUBLE, OFF(heartbeat_s), 0.05, 1e300, 15, NULL,
     "event-stream heartbeat (s)", NULL},
    {"--retention-days", "D", OPT_DOUBLE, OFF(retention_days), 0, 1e300, 0, NULL,
     "delete finished runs older than D days; 0 = keep", NULL},
    {"--render-threads", "N", OPT_INT, OFF(render_threads), 1, 64, 2, NULL,
     "PNG render threads, one GL context each", NULL},
    {"--render-cache-mb", "M", OPT_DOUBLE, OFF(render_cache_mb), 0, 1e300, 256, NULL,
     "bound of the PNG cache in DIR/render-cache (MB); 0 = off", NULL},
    {"--analysis-threads", "N", OPT_INT, OFF(analysis_threads), 1, 64, 2, NULL,
     "threads for /v1/statics, /v1/stability and /v1/design", NULL},
    {"--analysis-queue", "N", OPT_INT, OFF(analysis_queue), 0, 100000, 8, NULL,
     "analyses waiting for a thread before 503 and Retry-After", NULL},
    {"--analysis-timeout", "S", OPT_DOUBLE, OFF(analysis_timeout_s), 0.1, 86400, 10, NULL,
     "wall-clock budget of one analysis (s); past it 503", NULL},
    {"--max-statics-iterations", "N", OPT_LONG, OFF(max_statics_iterations), 0, 1e12, 1e7, NULL,
     "bound of simulation.statics_max_iterations; 0 = none", NULL},
    {"--max-samples", "N", OPT_DOUBLE, OFF(max_samples), 0, 1e300, 1e6, NULL,
     "trajectory rows per run; 0 = no limit", NULL},
    {"--max-trajectory-mb", "M", OPT_DOUBLE, OFF(max_trajectory_mb), 0, 1e300, 1024, NULL,
     "trajectory file per run (MB); 0 = no limit", NULL},
    {"--min-free-mb", "M", OPT_DOUBLE, OFF(min_free_mb), 0, 1e300, 64, NULL,
     "free space in DIR below which the store counts as full (MB)", NULL},
    {"--data-quota-mb", "M", OPT_DOUBLE, OFF(data_quota_mb), 0, 1e300, 0, NULL,
     "trajectories + store in DIR (MB); 0 = no quota", NULL},
    {"--quota-purge", "0|1", OPT_INT, OFF(quota_purge), 0, 1, 0, NULL,
     "1: at the quota delete the oldest finished runs instead of 507", NULL},
    {"--store", "URL", OPT_STR, OFF(store), 0, 0, 0, NULL,
     "the shared store of several replicas: a PostgreSQL URL\n"
     "(postgres://user@host:5432/db; or $AEROTETHER_STORE). Default:\n"
     "the SQLite file in DIR",
     NULL},
    {"--replica-id", "ID", OPT_STR, OFF(replica_id), 0, 0, 0, NULL,
     "this replica's name in run records and /metrics (default: the\nhost name)", NULL},
    {"--lease", "S", OPT_DOUBLE, OFF(lease_s), 1, 3600, 15, NULL,
     "shared store: a claimed run's lease, renewed every S/3; a\n"
     "replica silent for S s loses its runs to the others (s)",
     NULL},
    {"--batch-max-runs", "N", OPT_INT, OFF(batch_max_runs), 1, 1000000, 10000, NULL,
     "runs per batch", NULL},
    {"--batch-inflight", "N", OPT_INT, OFF(batch_inflight), 0, 1024, 0, NULL,
     "batch runs queued or running at once; 0 = --workers", NULL},
    {"--api-dir", "DIR", OPT_STR, OFF(api_dir), 0, 0, 0, "api",
     "where openapi.json and examples/ are", NULL},
    {"--static-dir", "DIR", OPT_STR, OFF(static_dir), 0, 0, 0, "static", "dashboard files", NULL},
    {"--log-level", "L", OPT_FN, 0, 0, 0, 0, "info", "error, warn, info, debug", opt_log_level},
};
#undef OFF
enum { N_OPTIONS = (int)(sizeof options / sizeof options[0]) };

/* Stores x (already checked against the row's bounds) in the row's field. */
static void set_number(server_config *cfg, const server_option *o, double x) {
  char *f = (char *)cfg + o->offset;
  switch (o->type) {
  case OPT_INT:
    *(int *)(void *)f = (int)x;
    break;
  case OPT_UINT:
    *(unsigned *)(void *)f = (unsigned)x;
    break;
  case OPT_LONG:
    *(long *)(void *)f = (long)x;
    break;
  case OPT_SIZE:
    *(size_t *)(void *)f = (size_t)x;
    break;
  case OPT_DOUBLE:
    *(double *)(void *)f = x;
    break;
  default:
    break;
  }
}

server_config server_default_config(void) {
  server_config cfg;
  memset(&cfg, 0, sizeof cfg);
  for (int i = 0; i < N_OPTIONS; i++) {
    const server_option *o = &options[i];
    if (o->type == OPT_STR)
      *(const char **)(void *)((char *)&cfg + o->offset) = o->str;
    else if (o->type != OPT_FN)
      set_number(&cfg, o, o->num);
  }
  cfg.token = NULL;
  cfg.auth_reads = 0;
  cfg.progress_interval_s = 0.1; /* no flag: the least wall time between progress events */
  return cfg;
}

/* The default as --help prints it. */
static void format_default(const server_option *o, char *buf, size_t len) {
  if (o->type == OPT_STR || o->type == OPT_FN)
    snprintf(buf, len, "%s", o->str ? o->str : "");
  else if (o->type == OPT_DOUBLE && o->num >= 1e6)
    snprintf(buf, len, "%.0f", o->num);
  else
    snprintf(buf, len, "%.15g", o->num);
}

static void usage(FILE *f) {
  fprintf(f, "usage: aerotether serve [options]\n\n"
             "Runs the HTTP service: submit scenarios, stream progress, fetch results.\n\n");
  for (int i = 0; i < N_OPTIONS; i++) {
    const server_option *o = &options[i];
    char head[48], def[48];
    snprintf(head, sizeof head, "%s %s", o->flag, o->metavar);
    format_default(o, def, sizeof def);
    fprintf(f, "  %-24s", head);
    for (const char *p = o->help; *p;) {
      size_t n = strcspn(p, "\n");
      int last = p[n] == '\0';
      fprintf(f, "%.*s", (int)n, p);
      if (last && def[0]) fprintf(f, " (default %s)", def);
      fputc('\n', f);
      p += n + !last;
      if (!last) fprintf(f, "  %-24s", "");
    }
  }
  fprintf(f, "  %-24sthis text\n\n", "-h, --help");
  fprintf(f, "SIGINT/SIGTERM stop the server: running runs go back to the queue and restart on\n"
             "the next start with the same --data.\n");
}

static int parse_number(const server_option *o, const char *v, double *out) {
  char *end;
  errno = 0;
  double x = v ? strtod(v, &end) : 0;
  int integral = o->type != OPT_DOUBLE;
  if (!v || !*v || *end || errno || !isfinite(x) || x < o->lo || x > o->hi ||
      (integral && x != floor(x))) {
    if (integral)
      fprintf(stderr, "aerotether serve: %s needs an integer %.0f..%.0f\n", o->flag, o->lo, o->hi);
    else
      fprintf(stderr, "aerotether serve: %s needs a number %g..%g\n", o->flag, o->lo, o->hi);
    return -1;
  }
  *out = x;
  return 0;
}

static int opt_token_file(cli_state *st, const char *flag, const char *path) {
  FILE *f = fopen(path, "r");
  if (!f) {
    fprintf(stderr, "aerotether serve: cannot read %s %s: %s\n", flag, path, strerror(errno));
    return -1;
  }
  char buf[512] = "";
  char *ok = fgets(buf, sizeof buf, f);
  fclose(f);
  size_t n = ok ? strlen(buf) : 0;
  while (n && (buf[n - 1] == '\n' || buf[n - 1] == '\r' || buf[n - 1] == ' '))
    buf[--n] = 0;
  if (n == 0) {
    fprintf(stderr, "aerotether serve: %s %s is empty\n", flag, path);
    return -1;
  }
  free(st->token);
  st->token = strdup(buf);
  st->cfg->token = st->token;
  return st->token ? 0 : -1;
}

static int opt_log_level(cli_state *st, const char *flag, const char *val) {
  (void)st;
  for (int l = 0; l < SRV_LOG_LEVEL_COUNT; l++)
    if (strcmp(val, srv_log_level_names[l]) == 0) {
      srv_log_set_level((srv_log_level)l);
      return 0;
    }
  fprintf(stderr, "aerotether serve: %s is error, warn, info or debug\n", flag);
  return -1;
}

static int opt_auth(cli_state *st, const char *flag, const char *val) {
  if (strcmp(val, "write") == 0 || strcmp(val, "writes") == 0) {
    st->cfg->auth_reads = 0;
  } else if (strcmp(val, "read,write") == 0 || strcmp(val, "write,read") == 0) {
    st->cfg->auth_reads = 1;
  } else {
    fprintf(stderr, "aerotether serve: %s is write or read,write\n", flag);
    return -1;
  }
  return 0;
}

/* Parses argv into st->cfg. Returns 0, 1 after --help, -1 on a usage error (printed). */
static int parse_args(int argc, char **argv, cli_state *st) {
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
      usage(stdout);
      return 1;
    }
    const server_option *o = NULL;
    for (int k = 0; k < N_OPTIONS && !o; k++)
      if (strcmp(a, options[k].flag) == 0) o = &options[k];
    if (!o) {
      fprintf(stderr, "aerotether serve: unknown option '%s' (see --help)\n", a);
      return -1;
    }
    const char *val = i + 1 < argc ? argv[++i] : NULL;
    if (!val) {
      fprintf(stderr, "aerotether serve: %s needs a value\n", a);
      return -1;
    }
    double x;
    if (o->type == OPT_FN) {
      if (o->fn(st, o->flag, val)) return -1;
    } else if (o->type == OPT_STR) {
      *(const char **)(void *)((char *)st->cfg + o->offset) = val;
    } else {
      if (parse_number(o, val, &x)) return -1;
      set_number(st->cfg, o, x);
    }
  }
  return 0;
}

int server_serve_main(int argc, char **argv) {
  server_config cfg = server_default_config();
  const char *env_store = getenv("AEROTETHER_STORE");
  if (env_store && *env_store) cfg.store = env_store;
  cli_state st = {.cfg = &cfg};
  int rc = parse_args(argc, argv, &st);
  if (rc) {
    free(st.token);
    return rc > 0 ? 0 : 2;
  }

  /* Block the stop signals in every thread; this one waits for them. */
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, NULL);
  signal(SIGPIPE, SIG_IGN);

  server *s = NULL;
  char err[512] = "";
  if (server_start(&cfg, &s, err, sizeof err)) {
    fprintf(stderr, "aerotether serve: %s\n", err);
    free(st.token);
    return 1;
  }
  SRV_LOG(INFO, "listening on http://%s:%d (data %s, store %s, %d workers, queue %d%s)", cfg.bind,
          server_port(s), cfg.data_dir, cfg.store ? "postgres" : "sqlite", cfg.workers,
          cfg.queue_max,
          !cfg.token       ? ""
          : cfg.auth_reads ? ", token required"
                           : ", token required for writes");
  int sig = 0;
  sigwait(&set, &sig);
  SRV_LOG(INFO, "%s: stopping (running runs return to the queue)",
          sig == SIGINT ? "SIGINT" : "SIGTERM");
  server_stop(s);
  free(st.token);
  SRV_LOG(INFO, "stopped");
  return 0;
}
