/* tests/bench/bench_traj.c - trajectory storage: binary rows during the run (now) against
 * text CSV rows (the service's format before, still readable; the CLI's trajectory.csv,
 * which server/traj_pipe formats off the step loop), in one invocation, interleaved:
 *
 *   1. the sample hook: writing one row of api/examples/lar-spherical-turbulent.json (its
 *      real values, captured from a run) through a 64 KiB stdio buffer to a file, as the
 *      service's worker does: ns per row, text vs binary, min and median of REPS;
 *   2. the service path: that scenario submitted to two in-process servers (1 worker each,
 *      one storing binary, one text CSV), the run's own wall time (summary run.wall_s,
 *      everything from the statics to the last row), at output_dt_s 0.1 (the example, 300 s
 *      at dt 1 ms) and at every step (a worst case, BENCH_TRAJ_STEP_S simulated seconds,
 *      default 20): min and median, and the ratio (BENCH_TRAJ_REPS repetitions, default 3);
 *   3. the stored bytes per row (file, and zlib level 6 as the PostgreSQL chunks store it);
 *   4. the export: GET .../trajectory (CSV) of the same run from each store: a binary file
 *      pays the number formatting here instead of during the run;
 *   5. the export's number format: the captured values printed with "%.17g" (the format
 *      before) and as their shortest round-trip text (api/numtext.h, now): ns and bytes per
 *      value, min and median of REPS, interleaved.
 * Prints /proc/loadavg before and after: the machine is shared.
 * BENCH_TRAJ_NO_SERVICE=1 skips parts 2.-4.
 * BENCH_TRAJ_HOOK=text|binary runs only part 1 with that writer, once, for callgrind:
 *   valgrind --tool=callgrind --toggle-collect=write_rows build/bench_traj
 * (instructions inside write_rows / the rows printed = instructions per row). */
#define _DEFAULT_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

#include "api/file.h"
#include "api/numtext.h"
#include "api/runner.h"
#include "api/scenario.h"
#include "api/trajectory.h"
#include "server/serve.h"
#include "tests/http_client.h"
#include "tests/support.h"

enum { REPS = 5, MAX_SERVICE_REPS = 15, CAPTURE = 2000 };
static int service_reps = 3; /* BENCH_TRAJ_REPS */

static void loadavg(const char *when) {
  printf("loadavg %s: %s\n", when, support_loadavg());
}

static double mono(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The scenario text with output_dt_s and duration_s replaced. */
static char *scenario(double output_dt_s, double duration_s) {
  size_t len = 0;
  char *text = api_read_file("api/examples/lar-spherical-turbulent.json", 1 << 20, &len);
  if (!text) return NULL;
  cJSON *d = cJSON_ParseWithLength(text, len);
  free(text);
  cJSON *sim = cJSON_GetObjectItem(d, "simulation");
  cJSON_ReplaceItemInObject(sim, "output_dt_s", cJSON_CreateNumber(output_dt_s));
  if (duration_s > 0) cJSON_ReplaceItemInObject(sim, "duration_s", cJSON_CreateNumber(duration_s));
  char *out = cJSON_PrintUnformatted(d);
  cJSON_Delete(d);
  return out;
}

/* ---- 1. the sample hook ---------------------------------------------------------------- */

typedef struct capture {
  int n, rows, ncol;
  double *v; /* CAPTURE x ncol: t_s, then the channels */
  sim_channels ch;
} capture;

static int cap_header(void *u, const sim_channels *ch) {
  capture *c = u;
  c->n = ch->n;
  c->ncol = ch->n + 1;
  c->v = malloc((size_t)CAPTURE * (size_t)c->ncol * sizeof *c->v);
  c->ch.n = ch->n;
  c->ch.ch = malloc((size_t)ch->n * sizeof *c->ch.ch);
  memcpy(c->ch.ch, ch->ch, (size_t)ch->n * sizeof *ch->ch);
  for (int k = 0; k < ch->n; k++)
    c->ch.ch[k].unit = ch->ch[k].unit ? strdup(ch->ch[k].unit) : NULL;
  return !c->v;
}

static int cap_sample(void *u, double t, const double *row, int n) {
  capture *c = u;
  if (c->rows == CAPTURE) return 1;
  double *d = c->v + (size_t)c->rows++ * (size_t)c->ncol;
  d[0] = t;
  memcpy(d + 1, row, (size_t)n * sizeof *row);
  return 0;
}

/* Writes the captured rows with one of the writers; seconds per row. */
static double write_rows(const capture *c, int binary, const char *path) {
  FILE *f = fopen(path, "wb");
  if (!f) return NAN;
  setvbuf(f, NULL, _IOFBF, 1 << 16); /* as server/jobs.c */
  if (binary)
    api_traj_bin_write_header(f, &c->ch);
  else
    api_traj_write_header(f, &c->ch);
  double t0 = mono();
  for (int i = 0; i < c->rows; i++) {
    const double *d = c->v + (size_t)i * (size_t)c->ncol;
    if (binary)
      api_traj_bin_write_row(f, d[0], d + 1, c->n);
    else
      api_traj_write_row(f, d[0], d + 1, c->n);
  }
  fflush(f);
  double dt = mono() - t0;
  fclose(f);
  return dt / c->rows;
}

/* Formats every captured value with "%.17g" (shortest = 0) or api_numtext; seconds per value,
 * and the text bytes per value in *bytes. */
static double format_values(const capture *c, int shortest, double *bytes) {
  char b[API_NUMTEXT_MAX];
  size_t n = (size_t)c->rows * (size_t)c->ncol, total = 0;
  double t0 = mono();
  for (size_t i = 0; i < n; i++)
    total += (size_t)(shortest ? api_numtext(c->v[i], b) : snprintf(b, sizeof b, "%.17g", c->v[i]));
  double dt = mono() - t0;
  *bytes = (double)total / (double)n;
  return dt / (double)n;
}

/* ---- 2.-4. the service path ------------------------------------------------------------ */

typedef struct svc {
  server *srv;
  int port;
  char dir[64];
} svc;

static int svc_start(svc *s, int traj_text) {
  snprintf(s->dir, sizeof s->dir, "/tmp/aerotether-bench-traj-XXXXXX");
  if (!mkdtemp(s->dir)) return -1;
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.data_dir = s->dir;
  cfg.workers = 1;
  cfg.http_threads = 2;
  cfg.render_threads = 1;
  cfg.max_trajectory_mb = 0; /* the every-step case is large */
  cfg.max_samples = 0;
  cfg.traj_text = traj_text;
  char err[256];
  if (server_start(&cfg, &s->srv, err, sizeof err)) {
    fprintf(stderr, "bench_traj: %s\n", err);
    return -1;
  }
  s->port = server_port(s->srv);
  return 0;
}

static void svc_stop(svc *s) {
  server_stop(s->srv);
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", s->dir);
  if (system(cmd) != 0) fprintf(stderr, "bench_traj: cannot remove %s\n", s->dir);
}

typedef struct run_out {
  char id[64];
  double wall_s; /* the summary's run.wall_s */
  long rows;
} run_out;

static int run_on(svc *s, const char *body, run_out *o) {
  port = s->port;
  submit(body, o->id);
  if (wait_status(o->id, "succeeded", 900) < 0) {
    fprintf(stderr, "bench_traj: run %s did not succeed\n", o->id);
    return -1;
  }
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/result", o->id);
  resp r = get(path);
  cJSON *j = json(&r);
  const cJSON *run = cJSON_GetObjectItem(j, "run");
  o->wall_s = cJSON_GetNumberValue(cJSON_GetObjectItem(run, "wall_s"));
  o->rows = (long)cJSON_GetNumberValue(cJSON_GetObjectItem(run, "samples"));
  cJSON_Delete(j);
  resp_free(&r);
  return isfinite(o->wall_s) ? 0 : -1;
}

/* The stored file's bytes and their zlib level-6 size. */
static void stored_bytes(const svc *s, const char *id, double *raw, double *z) {
  char p[256];
  snprintf(p, sizeof p, "%s/runs/%s.csv", s->dir, id);
  size_t n = 0;
  char *b = api_read_file(p, (size_t)1 << 31, &n);
  *raw = (double)n;
  uLongf zl = compressBound((uLong)n);
  unsigned char *zb = malloc(zl);
  *z = b && zb && compress2(zb, &zl, (const Bytef *)b, (uLong)n, 6) == Z_OK ? (double)zl : NAN;
  free(zb);
  free(b);
}

/* GET the whole CSV: seconds; *bytes its size. */
static double export_csv(const svc *s, const char *id, double *bytes) {
  port = s->port;
  char path[128];
  snprintf(path, sizeof path, "/v1/runs/%s/trajectory", id);
  double t0 = mono();
  resp r = get(path);
  double dt = mono() - t0;
  *bytes = (double)r.len;
  long code = r.code;
  resp_free(&r);
  return code == 200 ? dt : NAN;
}

static void service_case(svc s[2], const char *label, const char *body) {
  double wall[2][MAX_SERVICE_REPS], ratio[MAX_SERVICE_REPS];
  run_out last[2];
  for (int rep = 0; rep < service_reps; rep++) {
    for (int k = 0; k < 2; k++) { /* alternate which store goes first */
      int w = (rep + k) % 2;
      if (run_on(&s[w], body, &last[w])) exit(1);
      wall[w][rep] = last[w].wall_s;
    }
    ratio[rep] = wall[1][rep] / wall[0][rep];
  }
  double mn[2], md[2];
  for (int w = 0; w < 2; w++) {
    double v[MAX_SERVICE_REPS];
    memcpy(v, wall[w], sizeof v);
    md[w] = support_median(v, service_reps);
    mn[w] = v[0];
  }
  double rmed = support_median(ratio, service_reps);
  long rows = last[0].rows;
  printf("%s, %ld rows: run wall binary min %.3f s median %.3f s; text CSV min %.3f s median "
         "%.3f s; text/binary min %.3fx, median %.3fx; saved per row %.1f us (medians)\n",
         label, rows, mn[0], md[0], mn[1], md[1], mn[1] / mn[0], rmed,
         1e6 * (md[1] - md[0]) / (double)rows);
  double raw[2], z[2], eb[2], et[2];
  for (int w = 0; w < 2; w++) {
    stored_bytes(&s[w], last[w].id, &raw[w], &z[w]);
    et[w] = export_csv(&s[w], last[w].id, &eb[w]);
  }
  printf("%s stored per row: binary %.0f B (zlib %.0f B), text CSV %.0f B (zlib %.0f B): "
         "binary/text %.3f (zlib %.3f)\n",
         label, raw[0] / rows, z[0] / rows, raw[1] / rows, z[1] / rows, raw[0] / raw[1],
         z[0] / z[1]);
  printf("%s export GET CSV (%.1f MB, the same bytes: %s): from binary %.3f s, from text "
         "%.3f s (%.1f vs %.1f us per row)\n",
         label, eb[0] / 1048576.0, eb[0] == eb[1] ? "yes" : "NO", et[0], et[1], 1e6 * et[0] / rows,
         1e6 * et[1] / rows);
}

int main(void) {
  loadavg("before");
  /* 1. the hook, on real rows */
  char *body = scenario(0, 2.0);
  api_scenario *sc = NULL;
  api_errors errs;
  memset(&errs, 0, sizeof errs);
  if (!body || api_scenario_parse(body, strlen(body), &sc, &errs)) {
    fprintf(stderr, "bench_traj: the example does not parse\n");
    return 1;
  }
  capture c = {0};
  api_run_sink sink = {.user = &c, .on_header = cap_header, .on_sample = cap_sample};
  cJSON *summary = NULL;
  sim_error serr;
  api_run(sc, &sink, &summary, &serr);
  cJSON_Delete(summary);
  api_scenario_free(sc);
  free(body);
  if (c.rows < CAPTURE) {
    fprintf(stderr, "bench_traj: %d rows captured\n", c.rows);
    return 1;
  }
  char path[] = "/tmp/aerotether-bench-traj-row-XXXXXX";
  int fd = mkstemp(path);
  if (fd < 0) return 1;
  close(fd);
  const char *only = getenv("BENCH_TRAJ_HOOK");
  if (only) { /* one writer, once: callgrind's instructions per row */
    double dt = write_rows(&c, strcmp(only, "binary") == 0, path);
    unlink(path);
    printf("sample hook (%s), %d rows of %d values: %.2f us per row\n", only, c.rows, c.ncol,
           1e6 * dt);
    return 0;
  }
  double hook[2][REPS], hr[REPS];
  for (int rep = 0; rep < REPS; rep++) {
    for (int k = 0; k < 2; k++) {
      int b = (rep + k) % 2;
      hook[b][rep] = write_rows(&c, b, path);
    }
    hr[rep] = hook[0][rep] / hook[1][rep];
  }
  unlink(path);
  double hmd[2], hmn[2];
  for (int b = 0; b < 2; b++) {
    hmd[b] = support_median(hook[b], REPS);
    hmn[b] = hook[b][0];
  }
  printf("sample hook, %d values a row (%d rows x %d reps): text CSV min %.1f us "
         "median %.1f us; binary min %.2f us median %.2f us; text/binary median %.0fx\n",
         c.ncol, c.rows, REPS, 1e6 * hmn[0], 1e6 * hmd[0], 1e6 * hmn[1], 1e6 * hmd[1],
         support_median(hr, REPS));

  /* 5. the number format, on the same values */
  double fmt[2][REPS], fb[2] = {0, 0}, fr[REPS];
  for (int rep = 0; rep < REPS; rep++) {
    for (int k = 0; k < 2; k++) {
      int sh = (rep + k) % 2;
      fmt[sh][rep] = format_values(&c, sh, &fb[sh]);
    }
    fr[rep] = fmt[1][rep] / fmt[0][rep];
  }
  double fmn[2] = {fmt[0][0], fmt[1][0]};
  for (int rep = 1; rep < REPS; rep++)
    for (int k = 0; k < 2; k++)
      fmn[k] = fmt[k][rep] < fmn[k] ? fmt[k][rep] : fmn[k];
  printf("export number format, %d values: %%.17g min %.0f ns median %.0f ns, %.2f bytes a "
         "value; shortest round-trip min %.0f ns median %.0f ns, %.2f bytes a value; "
         "shortest/%%.17g time median %.2fx, bytes %.3fx\n",
         c.rows * c.ncol, 1e9 * fmn[0], 1e9 * support_median(fmt[0], REPS), fb[0], 1e9 * fmn[1],
         1e9 * support_median(fmt[1], REPS), fb[1], support_median(fr, REPS), fb[1] / fb[0]);

  /* 2.-4. the service */
  if (getenv("BENCH_TRAJ_NO_SERVICE")) return 0;
  svc s[2];
  if (svc_start(&s[0], 0) || svc_start(&s[1], 1)) return 1;
  const char *reps = getenv("BENCH_TRAJ_REPS");
  if (reps && atoi(reps) >= 1)
    service_reps = atoi(reps) < MAX_SERVICE_REPS ? atoi(reps) : MAX_SERVICE_REPS;
  const char *env = getenv("BENCH_TRAJ_STEP_S");
  double step_s = env ? atof(env) : 20.0;
  body = scenario(0.1, 0);
  service_case(s, "output_dt 0.1 s (300 s)", body);
  free(body);
  body = scenario(0, step_s);
  char label[64];
  snprintf(label, sizeof label, "every step (%.0f s)", step_s);
  service_case(s, label, body);
  free(body);
  svc_stop(&s[0]);
  svc_stop(&s[1]);
  loadavg("after");
  return 0;
}
