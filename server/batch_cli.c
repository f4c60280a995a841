/* server/batch_cli.c - the `batch` subcommand: a batch run locally on N threads.
 *
 * Writes into DIR: table.json, table.csv, stats.json, batch.json (the definition as read),
 * runs/NNNN.scenario.json and runs/NNNN.summary.json for every run (NNNN.error.txt when it
 * failed), and the charts: heatmap.png (a metric over the first two sweep axes) or
 * line.png (a metric over the one axis, with the Monte Carlo band).
 */
#include "server/batch_cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api/batch.h"
#include "api/batch_exec.h"
#include "api/exit_codes.h"
#include "api/file.h"
#include "render/chart.h"

static const char *const help =
    "usage: aerotether batch BATCH.json [--out DIR] [--jobs N] [--examples DIR]\n"
    "                        [--max-runs N] [--metric NAME] [--quiet]\n"
    "Runs a batch (api/batch.schema.json: a sweep, a Monte Carlo or a gain search over a\n"
    "base scenario) on N worker threads (default: the cores) and writes into DIR (default\n"
    "./batch-out): table.json and table.csv (one row per run: axis values, seed, metrics),\n"
    "stats.json (Monte Carlo percentiles and CDFs; a search's best point and history),\n"
    "runs/NNNN.scenario.json and runs/NNNN.summary.json, and heatmap.png (two or more sweep\n"
    "axes) or line.png (one axis) of --metric (default: the first metric).\n"
    "Every generated scenario is validated before anything runs. --examples: where a base\n"
    "{\"example\": NAME} is looked up (default: the batch file's ../ when it is under\n"
    "examples/batches/, else api/examples). --max-runs: the run limit (default 10000).\n"
    "Exit codes: 0 every run succeeded, 2 usage, 3 invalid batch, 4 some runs failed (the\n"
    "table is written), 5 I/O error, 1 internal error.\n";

typedef struct cli {
  const char *out;
  int bar, quiet, io_error, failed;
  double t0;
} cli;

static int write_text(const char *path, const char *text) {
  FILE *f = fopen(path, "w");
  if (!f) return -1;
  int bad = fputs(text, f) == EOF;
  if (fclose(f) != 0) bad = 1;
  return bad ? -1 : 0;
}

static int write_json(const char *path, const cJSON *j) {
  char *t = api_batch_print(j, 1);
  if (!t) return -1;
  size_t n = strlen(t);
  char *t2 = realloc(t, n + 2);
  if (!t2) {
    free(t);
    return -1;
  }
  t2[n] = '\n';
  t2[n + 1] = '\0';
  int rc = write_text(path, t2);
  free(t2);
  return rc;
}

static void on_done(void *user, int run, const api_batch_result *r, const char *err, int done,
                    int planned) {
  cli *c = user;
  char path[4200];
  if (r->state == API_BATCH_SUCCEEDED) {
    snprintf(path, sizeof path, "%s/runs/%04d.summary.json", c->out, run);
    if (write_json(path, r->summary)) c->io_error = 1;
  } else {
    c->failed++;
    snprintf(path, sizeof path, "%s/runs/%04d.error.txt", c->out, run);
    char line[600];
    snprintf(line, sizeof line, "%s\n", err);
    if (write_text(path, line)) c->io_error = 1;
    if (!c->quiet) fprintf(stderr, "%srun %d failed: %s\n", c->bar ? "\r" : "", run, err);
  }
  if (c->bar) {
    int fill = planned ? done * 40 / planned : 0;
    char bar[41];
    for (int i = 0; i < 40; i++)
      bar[i] = i < fill ? '#' : '.';
    bar[40] = '\0';
    double el = api_batch_clock() - c->t0;
    double eta = done ? el / done * (planned - done) : 0;
    fprintf(stderr, "\r[%s] %d/%d runs, %d failed, %.0f s, ETA %.0f s ", bar, done, planned,
            c->failed, el, eta);
  } else if (!c->quiet && (done % 10 == 0 || done == planned)) {
    fprintf(stderr, "%d/%d runs done, %d failed\n", done, planned, c->failed);
  }
}

/* The scenario files, written before anything runs (a search: as planned at the start). */
static int write_scenarios(const api_batch *b, const char *out) {
  api_batch_plan_info plan;
  api_batch_result *res = calloc((size_t)b->n_runs, sizeof *res);
  if (!res || api_batch_plan(b, res, b->n_runs, &plan)) {
    free(res);
    return -1;
  }
  int rc = 0;
  for (int i = 0; i < plan.planned && rc == 0; i++) {
    cJSON *doc = api_batch_scenario(b, &plan, i, NULL);
    char path[4200];
    snprintf(path, sizeof path, "%s/runs/%04d.scenario.json", out, i);
    rc = doc ? write_json(path, doc) : -1;
    cJSON_Delete(doc);
  }
  api_batch_plan_clear(&plan);
  free(res);
  return rc;
}

/* The search's later candidates, once known. */
static int write_search_scenarios(const api_batch *b, const api_batch_outcome *o, const char *out) {
  int rc = 0;
  for (int i = 0; i < o->n && rc == 0; i++) {
    char path[4200];
    snprintf(path, sizeof path, "%s/runs/%04d.scenario.json", out, i);
    cJSON *doc = api_batch_scenario(b, &o->plan, i, NULL);
    rc = doc ? write_json(path, doc) : -1;
    cJSON_Delete(doc);
  }
  return rc;
}

static int write_charts(const api_batch *b, const api_batch_outcome *o, const char *out,
                        const char *metric) {
  if (b->kind == API_BATCH_SEARCH || !b->has_sweep) return 0;
  unsigned char *png = NULL;
  size_t len = 0;
  char err[256] = "", path[4200];
  int rc;
  if (b->n_axes >= 2) {
    rc = chart_batch_heatmap(b, o->res, o->n, metric, 1, 0, &png, &len, NULL, err, sizeof err);
    snprintf(path, sizeof path, "%s/heatmap.png", out);
  } else {
    rc = chart_batch_line(b, o->res, o->n, metric, 0, &png, &len, err, sizeof err);
    snprintf(path, sizeof path, "%s/line.png", out);
  }
  if (rc) {
    fprintf(stderr, "aerotether batch: no chart: %s\n", err);
    return 0;
  }
  FILE *f = fopen(path, "wb");
  int bad = !f || fwrite(png, 1, len, f) != len;
  if (f && fclose(f) != 0) bad = 1;
  free(png);
  return bad ? -1 : 0;
}

static void default_examples(const char *path, char *out, size_t n) {
  const char *slash = strrchr(path, '/');
  snprintf(out, n, "api/examples");
  if (!slash) return;
  char dir[4096];
  snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
  size_t l = strlen(dir);
  if (l >= 8 && strcmp(dir + l - 8, "/batches") == 0) {
    dir[l - 8] = '\0';
    snprintf(out, n, "%s", dir);
  } else if (strcmp(dir, "batches") == 0) {
    snprintf(out, n, ".");
  }
}

int batch_cli_main(int argc, char **argv) {
  const char *path = NULL, *out = "batch-out", *examples = NULL, *metric = NULL;
  int jobs = (int)sysconf(_SC_NPROCESSORS_ONLN), max_runs = API_BATCH_DEFAULT_LIMIT, quiet = 0;
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "--help") == 0) {
      fputs(help, stdout);
      return 0;
    } else if (strcmp(a, "--out") == 0 && i + 1 < argc) {
      out = argv[++i];
    } else if (strcmp(a, "--jobs") == 0 && i + 1 < argc) {
      char *end;
      long v = strtol(argv[++i], &end, 10);
      if (*end || v < 1 || v > 1024) {
        fprintf(stderr, "aerotether batch: --jobs must be an integer in [1, 1024]\n");
        return EXIT_USAGE;
      }
      jobs = (int)v;
    } else if (strcmp(a, "--max-runs") == 0 && i + 1 < argc) {
      char *end;
      long v = strtol(argv[++i], &end, 10);
      if (*end || v < 1 || v > API_BATCH_MAX_LIMIT) {
        fprintf(stderr, "aerotether batch: --max-runs must be an integer in [1, %d]\n",
                API_BATCH_MAX_LIMIT);
        return EXIT_USAGE;
      }
      max_runs = (int)v;
    } else if (strcmp(a, "--examples") == 0 && i + 1 < argc) {
      examples = argv[++i];
    } else if (strcmp(a, "--metric") == 0 && i + 1 < argc) {
      metric = argv[++i];
    } else if (strcmp(a, "--quiet") == 0) {
      quiet = 1;
    } else if (a[0] == '-' && a[1] != '\0') {
      fprintf(stderr, "aerotether batch: unknown option %s (see --help)\n", a);
      return EXIT_USAGE;
    } else if (!path) {
      path = a;
    } else {
      fprintf(stderr, "aerotether batch: one batch at a time (see --help)\n");
      return EXIT_USAGE;
    }
  }
  if (jobs < 1) jobs = 1;
  if (!path) {
    fputs(help, stderr);
    return EXIT_USAGE;
  }
  size_t len = 0;
  char *text = api_read_file(path, (size_t)64 << 20, &len);
  if (!text) {
    fprintf(stderr, "aerotether batch: cannot read %s: %s\n", path, strerror(errno));
    return EXIT_IO;
  }
  char exdir[4096];
  if (examples)
    snprintf(exdir, sizeof exdir, "%s", examples);
  else
    default_examples(path, exdir, sizeof exdir);
  api_errors *errs = calloc(1, sizeof *errs);
  api_batch *b = NULL;
  int rc = errs ? api_batch_parse(text, len, exdir, max_runs, &b, errs) : -1;
  if (rc) {
    free(text);
    if (!errs) return EXIT_INTERNAL;
    fprintf(stderr, "%s: invalid batch (%d error%s):\n", path, errs->n, errs->n == 1 ? "" : "s");
    for (int i = 0; i < errs->n; i++)
      fprintf(stderr, "  %s: %s\n", errs->items[i].pointer[0] ? errs->items[i].pointer : "(root)",
              errs->items[i].message);
    if (errs->truncated) fprintf(stderr, "  (more errors not shown)\n");
    free(errs);
    return EXIT_INVALID;
  }
  free(errs);
  char p[4200];
  snprintf(p, sizeof p, "%s/runs", out);
  if ((mkdir(out, 0777) != 0 && errno != EEXIST) || (mkdir(p, 0777) != 0 && errno != EEXIST)) {
    fprintf(stderr, "aerotether batch: cannot create %s: %s\n", p, strerror(errno));
    free(text);
    api_batch_free(b);
    return EXIT_IO;
  }
  snprintf(p, sizeof p, "%s/batch.json", out);
  int io = write_text(p, text);
  free(text);
  if (!io) io = write_scenarios(b, out);
  if (io) {
    fprintf(stderr, "aerotether batch: cannot write into %s\n", out);
    api_batch_free(b);
    return EXIT_IO;
  }
  if (!quiet)
    fprintf(stderr, "batch %s: %s, %d run%s%s, %d thread%s\n", b->name,
            api_batch_kind_names[b->kind], b->n_runs, b->n_runs == 1 ? "" : "s",
            b->kind == API_BATCH_SEARCH ? " at most" : "", jobs, jobs == 1 ? "" : "s");
  cli c = {.out = out, .bar = !quiet && isatty(2), .quiet = quiet, .t0 = api_batch_clock()};
  api_batch_outcome o;
  if (api_batch_exec(b, jobs, api_batch_run_sim, on_done, &c, &o)) {
    fprintf(stderr, "aerotether batch: out of memory\n");
    api_batch_outcome_free(&o);
    api_batch_free(b);
    return EXIT_INTERNAL;
  }
  if (c.bar) fputc('\n', stderr);
  cJSON *table = api_batch_table(b, &o.plan, o.res, o.n);
  char *csv = api_batch_table_csv(b, &o.plan, o.res, o.n);
  cJSON *stats = api_batch_stats(b, &o.plan, o.res, o.n);
  if (stats) {
    cJSON_AddNumberToObject(stats, "wall_s", o.wall_s);
    cJSON_AddNumberToObject(stats, "jobs", jobs);
  }
  snprintf(p, sizeof p, "%s/table.json", out);
  io = !table || write_json(p, table);
  snprintf(p, sizeof p, "%s/table.csv", out);
  io |= !csv || write_text(p, csv);
  snprintf(p, sizeof p, "%s/stats.json", out);
  io |= !stats || write_json(p, stats);
  if (b->kind == API_BATCH_SEARCH) io |= write_search_scenarios(b, &o, out) != 0;
  io |= write_charts(b, &o, out, metric ? metric : b->metrics[0]) != 0;
  cJSON_Delete(table);
  free(csv);
  cJSON_Delete(stats);
  int failed = c.failed;
  if (!quiet)
    fprintf(stderr, "%d runs in %.1f s (%.0f runs/hour), %d failed; wrote %s/table.csv\n", o.n,
            o.wall_s, o.wall_s > 0 ? o.n / o.wall_s * 3600 : 0, failed, out);
  api_batch_outcome_free(&o);
  api_batch_free(b);
  if (io || c.io_error) {
    fprintf(stderr, "aerotether batch: write error in %s\n", out);
    return EXIT_IO;
  }
  return failed ? EXIT_SIM : 0;
}
