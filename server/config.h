/* server/config.h - the service's configuration (the options of `aerotether serve`):
 * the lowest header of the server, included by serve.h (the entry points) and http.h (the
 * server object), so that neither includes the other. The defaults, bounds and --help of
 * each field are rows of the option table in server/serve_cli.c. */
#ifndef SERVER_CONFIG_H
#define SERVER_CONFIG_H

#include <stddef.h>

typedef struct server_config {
  const char *bind;            /* IPv4 address to listen on ("127.0.0.1"; "0.0.0.0" = all) */
  int port;                    /* TCP port; 0 = any free port */
  const char *data_dir;        /* store and trajectory files ("./data") */
  const char *api_dir;         /* openapi.json and examples/ are read from here ("api") */
  const char *static_dir;      /* dashboard files ("static") */
  int workers;                 /* simulation threads */
  int queue_max;               /* queued runs before 429 */
  int http_threads;            /* HTTP polling threads */
  const char *token;           /* bearer token required for writes; NULL or "" = none */
  int auth_reads;              /* with a token: reads need it too (--auth read,write) */
  const char *cors_origins;    /* comma-separated allowed origins, "*" = any; NULL = no CORS */
  const char *allowed_hosts;   /* comma-separated Host names served on a non-loopback bind */
  size_t max_body_bytes;       /* request body limit of POST /v1/runs (413 beyond) (bytes) */
  size_t max_sync_body_bytes;  /* body limit of validate, design, statics, stability (bytes) */
  int max_big_parses;          /* bodies over 64 KiB parsed at once (503 beyond) */
  long max_json_values;        /* JSON values (items) in a body, counted before parsing */
  unsigned max_connections;    /* open connections in total */
  unsigned max_per_ip;         /* open connections per client address; 0 = no limit */
  unsigned timeout_s;          /* idle connection timeout (s) */
  double headers_timeout_s;    /* request line and headers must arrive within this (s) */
  double body_timeout_s;       /* a request body must arrive within this (s) */
  unsigned headroom;           /* connections kept for fast requests under a flood of slow ones */
  long max_nodes;              /* nodes per scenario */
  double max_steps;            /* integration steps per scenario */
  int max_attempts;            /* starts before a run interrupted by crashes is failed */
  double heartbeat_s;          /* SSE heartbeat interval (s) */
  double progress_interval_s;  /* least wall time between progress events of a run (s) */
  double retention_days;       /* finished runs older than this are deleted; 0 = keep */
  int render_threads;          /* PNG render threads, one render context each */
  double render_cache_mb;      /* bound of the PNG cache under data_dir (MB); 0 = no cache */
  int analysis_threads;        /* threads for /v1/statics, /v1/stability, /v1/design */
  int analysis_queue;          /* analyses waiting before 503 */
  double analysis_timeout_s;   /* wall-clock budget of one analysis (s) */
  long max_statics_iterations; /* bound of simulation.statics_max_iterations; 0 = none */
  double max_samples;          /* trajectory rows per run; 0 = no limit */
  double max_trajectory_mb;    /* trajectory file per run (MB); 0 = no limit */
  double min_free_mb;          /* below this free space in data_dir: not ready, runs stop (MB) */
  double data_quota_mb;        /* trajectories + store in data_dir (MB); 0 = no quota */
  int quota_purge;             /* 1: at the quota delete the oldest finished runs; 0: 507 */
  int batch_max_runs;          /* runs per batch (limit) */
  int batch_inflight;          /* batch runs queued or running at once; 0 = workers */
  const char *store;           /* postgres://... = the shared store; NULL = SQLite in data_dir */
  const char *replica_id;      /* this replica's name (run records, /metrics); NULL = host name */
  double lease_s;              /* shared store: lease of a claimed run (s) */
  int traj_text; /* 1: runs write text CSV trajectories (the format before the binary one;
                    for benchmarks and compatibility tests, no command-line option) */
} server_config;

server_config server_default_config(void);

#endif
