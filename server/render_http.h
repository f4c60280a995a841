/* server/render_http.h - GET /v1/runs/{id}/render/{view}.png: query parameters, the
 * PNG cache and the render threads (the HTTP glue lives in server/http.c).
 *
 * DESIGN
 * Rendering costs ~25-30 ms of CPU (render/, llvmpipe) plus reading the run's
 * trajectory CSV up to t, too long to hold one of MHD's polling threads (every
 * connection of that thread would wait), and a render_ctx serves one thread at a time.
 * So rendering runs on the render lane of the server's one pool (server/pool.h, after Redis
 * bio.c): N = --render-threads threads, each creating ONE render_ctx in itself (at its first
 * job: a server that never renders never loads GL) and reusing it for every request, fed by
 * the pool's bounded FIFO. A request that misses the cache is turned into an rhttp_job, its MHD
 * connection is suspended (no thread waits for it) and the job is queued; the render thread fills
 * the job's outcome and calls job->done, which resumes the connection; MHD then calls the access
 * handler again and http.c replies from the job. A pool of contexts borrowed by the polling threads
 * was rejected: a polling thread would still block for the render (and, when every context is busy,
 * on the pool's lock), stalling status polls and event streams on it. Full queue -> 503 +
 * Retry-After. Shutdown completes every queued job with 503 and resumes it before MHD stops (MHD
 * must not stop with suspended connections).
 *
 * Which state is drawn: the run's trajectory file <data>/runs/<id>.csv (what the
 * worker writes) is the source, drawn by rrun_recorded (server/render_run.h, shared
 * with `aerotether render`): the stored scenario is parsed and compiled, the file read
 * by the one trajectory reader (api/trajectory.h) and its rows fed to the render state
 * builder (render/state.h). The state at t is the latest row with t_row <= t +
 * output_dt/2 (t omitted: the last row); its element tensions are the recorded ones
 * ("<line>.e<k>.tension": what the simulator computed, winch lengths and damping
 * included); the aerostat trace of the track and profile views is every row up to it
 * (decimated to <= 2000 points by dropping every other one, deterministically); the
 * profile view's frames are the first rows at or after each frame time - output_dt/2.
 * The aerostat's velocity (for alpha and the relative wind) is the finite difference
 * of its last two rows.
 *
 * Cache: <data>/render-cache/<run id>-<16 hex>.png; the hex is the first 16 hex digits of
 * the SHA-256 of a canonical key: (renderer version, program version (it is in the
 * footer), run id, view, size, camera and profile parameters, t key).
 * The t key makes entries immutable: a finished run's file no longer changes, so the
 * requested t (or "end") identifies the image; a running run's rows up to a time are
 * final once written, so the key is the requested t when it is before the latest row,
 * else the latest row's time (read from the file's tail; the render then stops at
 * exactly that row). The same key always gives the same bytes (the renderer is
 * deterministic), so the ETag is the key hash and If-None-Match needs no file read.
 * Cache hits are served on the HTTP thread (one file read); writes go through a
 * temporary file and rename; the total size is bounded (--render-cache-mb): beyond
 * it the least recently used files (mtime, touched on every hit) are deleted down to
 * 80 % of the bound.
 *
 * Threads: rhttp_prepare on HTTP threads; jobs are owned by the request (http.c frees
 * them when the connection completes) and touched by one render thread between
 * rhttp_submit and done(). The pool mutex guards the queue and the cache byte count.
 */
#ifndef SERVER_RENDER_HTTP_H
#define SERVER_RENDER_HTTP_H

#include <stddef.h>

#include "api/scenario.h"
#include "server/metrics.h"
#include "server/outcome.h"
#include "server/pool.h"
#include "server/store.h"

#define RHTTP_FRAMES_MAX 16
#define RHTTP_MIN_PX     64
#define RHTTP_MAX_PX     2048

/* Validated query parameters of one render request. */
typedef struct rhttp_params {
  int view;           /* render_view */
  int width, height;  /* image size (pixels), 64..2048 */
  int has_t;          /* 0 = the end (the latest row) */
  double t_s;         /* requested time (s), >= 0 */
  int has_azimuth;    /* system/attitude camera */
  double azimuth_deg; /* from the target toward the camera, CCW from +X (deg) */
  int has_elevation;
  double elevation_deg; /* above the horizontal (deg) */
  double distance_m;    /* camera distance (m); 0 = fit */
  double fov_deg;       /* vertical field of view (deg); 0 = 35 */
  int n_frames;         /* profile view: earlier times superimposed */
  double frames_s[RHTTP_FRAMES_MAX];
  int has_profile_azimuth;
  double profile_azimuth_deg; /* profile view: horizontal axis, CCW from +X (deg) */
  double tension_max_N;       /* top of the colour scale (N); 0 = automatic */
} rhttp_params;

/* Returns the value of query parameter name, or NULL. */
typedef const char *(*rhttp_lookup)(void *user, const char *name);

/* 1 if name is a parameter of the render route. */
int rhttp_param_known(const char *name);
/* The names, comma-separated, for error messages. */
extern const char rhttp_param_names[];

/* Reads and checks every parameter (bounds, units, which view it applies to); errors
 * go to errs with the parameter's name as pointer. Returns 0 when errs is empty. */
int rhttp_parse_params(int view, rhttp_lookup get, void *user, rhttp_params *p, api_errors *errs);

typedef struct rhttp_pool rhttp_pool;

typedef struct rhttp_job {
  /* in */
  char run_id[STORE_ID_LEN];
  char *scenario; /* stored scenario JSON (owned) */
  int terminal;   /* the run has finished: its trajectory file is final */
  rhttp_params p;
  /* set by rhttp_prepare */
  int has_cutoff;    /* render the latest row with t <= cutoff_t (+ tolerance if loose) */
  double cutoff_t_s; /* (s) */
  int cutoff_exact;  /* 1: cutoff is a row's own time (no output_dt/2 tolerance) */
  char key_hash[17]; /* cache key, 16 hex digits */
  char path[4200];   /* cache file */
  int cacheable;
  /* out */
  task_outcome out;   /* 200, 304 or the problem; done resumes the request */
  char param[32];     /* the query parameter at fault, "" if none */
  char message[320];  /* its message */
  unsigned char *png; /* owned */
  size_t len;
  double t_used_s; /* simulated time of the state drawn (s) */
  int cache_hit;
  double render_ms;         /* wall time of the render (ms), 0 on a hit */
  pool_task task;           /* on the server pool's render lane */
  struct rhttp_pool *owner; /* set by rhttp_submit */
} rhttp_job;

/* The render lane of the server's pool (server/pool.h): threads render threads (>= 1), each
 * creating one render_ctx at its first render (its local slot) and reusing it; a bounded
 * queue of 32 renders; pool_shutdown answers the queued renders 503 (calling done). */
pool_lane_config rhttp_lane_config(int threads);

/* Renders on tp's render lane; the cache under data_dir holds at most cache_max_bytes
 * (0 = no cache). A render context that cannot be created does not stop the server:
 * renders then answer 503 render-unavailable. */
rhttp_pool *rhttp_pool_create(task_pool *tp, const char *data_dir, size_t cache_max_bytes,
                              metrics *m, char *err, size_t errlen);
void rhttp_pool_free(rhttp_pool *p);

/* A new job for a run (copies scenario); NULL when out of memory. */
rhttp_job *rhttp_job_new(const char *run_id, const char *scenario, int terminal,
                         const rhttp_params *params);
void rhttp_job_free(rhttp_job *j);

enum { RHTTP_DONE = 0, RHTTP_RENDER = 1 };
/* HTTP thread: finds the state the request means (the CSV's tail for a running run),
 * computes the cache key and serves a hit (or 304 when if_none_match matches).
 * RHTTP_DONE: the job's outcome is set; RHTTP_RENDER: submit it. */
int rhttp_prepare(rhttp_pool *p, rhttp_job *j, const char *if_none_match);
/* Queues a job for a render thread. On refusal (queue full, stopping) the outcome is a
 * 503 and done is called before this returns. */
void rhttp_submit(rhttp_pool *p, rhttp_job *j);

/* Deletes the cached images of a run (after retention deletes the run). */
void rhttp_cache_forget(rhttp_pool *p, const char *run_id);

typedef struct rhttp_stats {
  int threads, threads_ready, queue_depth; /* threads_ready: with a render context */
  size_t cache_bytes, cache_max_bytes;
} rhttp_stats;
void rhttp_get_stats(rhttp_pool *p, rhttp_stats *out);

#endif
