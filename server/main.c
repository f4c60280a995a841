/* server/main.c - the aerotether binary: one table of subcommands (name, synopsis,
 * entry point) drives dispatch and the top-level help; the exit codes are declared once,
 * in api/exit_codes.h, and every command's help prints them from there. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "api/checks.h"
#include "api/design.h"
#include "api/exit_codes.h"
#include "api/file.h"
#include "api/provenance.h"
#include "api/runner.h"
#include "api/scenario.h"
#include "api/stability.h"
#include "server/batch_cli.h"
#include "server/limits.h"
#include "server/render_cli.h"
#include "server/report_files.h"
#include "server/serve.h"
#include "server/traj_pipe.h"

static const char *const exit_help = AT_EXIT_HELP;

/* Scenarios and requests larger than this are refused (not a scenario). */
#define CLI_MAX_INPUT ((size_t)1 << 30)

/* mkdir -p: path and every missing parent; 0, or -1 with errno set. */
static int mkdir_p(const char *path) {
  char buf[4096];
  size_t n = strlen(path);
  if (n == 0 || n >= sizeof buf) {
    errno = ENAMETOOLONG;
    return -1;
  }
  memcpy(buf, path, n + 1);
  for (char *p = buf + 1; *p; p++)
    if (*p == '/') {
      *p = 0;
      if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
      *p = '/';
    }
  if (mkdir(buf, 0777) != 0 && errno != EEXIST) return -1;
  struct stat st;
  if (stat(buf, &st) != 0) return -1;
  if (!S_ISDIR(st.st_mode)) {
    errno = ENOTDIR;
    return -1;
  }
  return 0;
}

/* The file's text (path "-": standard input), or NULL after printing why it cannot be read. */
static char *read_all(const char *path, size_t *len) {
  char *text = api_read_file(path, CLI_MAX_INPUT, len);
  if (!text) fprintf(stderr, "aerotether: cannot read %s: %s\n", path, strerror(errno));
  return text;
}

/* Parses and validates a scenario's text (read from path); prints the errors; returns 0
 * or an exit code. */
static int parse_scenario(const char *path, const char *text, size_t len, api_scenario **sc) {
  api_errors *errs = calloc(1, sizeof *errs);
  if (!errs) return EXIT_INTERNAL;
  int rc = api_scenario_parse(text, len, sc, errs);
  if (rc) {
    fprintf(stderr, "%s: invalid scenario (%d error%s):\n", path, errs->n, errs->n == 1 ? "" : "s");
    for (int i = 0; i < errs->n; i++)
      fprintf(stderr, "  %s: %s\n", errs->items[i].pointer[0] ? errs->items[i].pointer : "(root)",
              errs->items[i].message);
    if (errs->truncated) fprintf(stderr, "  (more errors not shown)\n");
    free(errs);
    return EXIT_INVALID;
  }
  free(errs);
  return 0;
}

/* Loads and validates; prints errors; returns 0 or an exit code. When keep is given, the
 * file's text is kept there (*keep, *keep_len; free it) on success. */
static int load_keep(const char *path, api_scenario **sc, char **keep, size_t *keep_len) {
  size_t len = 0;
  char *text = read_all(path, &len);
  if (!text) return EXIT_IO;
  int rc = parse_scenario(path, text, len, sc);
  if (keep && !rc) {
    *keep = text;
    *keep_len = len;
  } else {
    free(text);
  }
  return rc;
}

static int load(const char *path, api_scenario **sc) {
  return load_keep(path, sc, NULL, NULL);
}

static int cmd_validate(int argc, char **argv) {
  if (argc != 2 || strcmp(argv[1], "--help") == 0) {
    fprintf(argc == 2 ? stdout : stderr,
            "usage: aerotether validate SCENARIO.json\n"
            "Checks a scenario (a path, or - for standard input) and prints every error with its\n"
            "JSON pointer, bound and unit.\n%s",
            exit_help);
    return argc == 2 ? 0 : EXIT_USAGE;
  }
  api_scenario *sc = NULL;
  int rc = load(argv[1], &sc);
  if (rc) return rc;
  printf("%s: valid: %d points, %d lines, %ld nodes, %.0f steps of %g s with %s\n", argv[1],
         sc->system.n_points, sc->system.n_lines, sc->total_nodes, sc->total_steps, sc->run.dt_s,
         sc->run.integrator->name);
  double rows, per_row;
  server_output_size(sc, &rows, &per_row);
  if (sc->trajectory)
    printf("%s: output: %.0f rows x %.0f values, a CSV of at most %.1f MB (the service stores "
           "%.1f MB of binary rows)\n",
           argv[1], rows, per_row, rows * per_row * SERVER_BYTES_PER_VALUE / 1048576.0,
           rows * per_row * SERVER_STORED_BYTES_PER_VALUE / 1048576.0);
  else
    printf("%s: output: no trajectory (simulation.trajectory is false): the summary only\n",
           argv[1]);
  cJSON *w = cJSON_CreateArray();
  rc = api_scenario_warnings(sc, rows, per_row, SERVER_BYTES_PER_VALUE, w);
  api_scenario_free(sc);
  const cJSON *it;
  cJSON_ArrayForEach(it, w) {
    printf("%s: warning: %s: %s\n", argv[1], cJSON_GetObjectItem(it, "code")->valuestring,
           cJSON_GetObjectItem(it, "message")->valuestring);
  }
  cJSON_Delete(w);
  if (rc) fprintf(stderr, "%s: the model could not be built for the checks\n", argv[1]);
  return rc ? EXIT_INTERNAL : 0;
}

/* Prints the errors of a request the way load() does. */
static void print_errors(const char *path, const api_errors *errs) {
  fprintf(stderr, "%s: invalid request (%d error%s):\n", path, errs->n, errs->n == 1 ? "" : "s");
  for (int i = 0; i < errs->n; i++)
    fprintf(stderr, "  %s: %s\n", errs->items[i].pointer[0] ? errs->items[i].pointer : "(root)",
            errs->items[i].message);
  if (errs->truncated) fprintf(stderr, "  (more errors not shown)\n");
}

/* Prints out as JSON on stdout and frees it; 0, or EXIT_INTERNAL when it cannot. */
static int print_json(cJSON *out) {
  char *json = cJSON_Print(out);
  cJSON_Delete(out);
  if (!json) return EXIT_INTERNAL;
  puts(json);
  free(json);
  return 0;
}

/* `design FILE` and the single-tether `statics FILE`: a synchronous JSON answer. */
/* A synchronous JSON request's text (read from path) answered by fn and printed. */
static int sync_text(const char *path, const char *text, size_t len,
                     int (*fn)(const char *, size_t, cJSON **, api_errors *)) {
  api_errors *errs = calloc(1, sizeof *errs);
  cJSON *out = NULL;
  int rc = errs ? fn(text, len, &out, errs) : -1;
  if (rc) {
    if (errs) print_errors(path, errs);
    free(errs);
    return errs ? EXIT_INVALID : EXIT_INTERNAL;
  }
  free(errs);
  return print_json(out);
}

static int cmd_sync(int argc, char **argv, int (*fn)(const char *, size_t, cJSON **, api_errors *),
                    const char *help) {
  if (argc != 2 || strcmp(argv[1], "--help") == 0) {
    fprintf(argc == 2 ? stdout : stderr, "%s%s", help, exit_help);
    return argc == 2 ? 0 : EXIT_USAGE;
  }
  size_t len = 0;
  char *text = read_all(argv[1], &len);
  if (!text) return EXIT_IO;
  int rc = sync_text(argv[1], text, len, fn);
  free(text);
  return rc;
}

static const char *const design_help =
    "usage: aerotether design REQUEST.json\n"
    "Envelope design (seed 004): line of sight, air and lifting gas, gross lift, payload over\n"
    "height, inverse sizing for a payload, envelope stresses and the fabric strength needed.\n"
    "REQUEST has \"kind\": \"design\" (api/design.schema.json; api/examples/adrde-2000m3.json).\n"
    "Prints the result as JSON on stdout.\n";

typedef struct cli_sink {
  FILE *csv;
  traj_pipe *pipe;  /* binary rows in, CSV text out of the step loop (server/traj_pipe.h) */
  int bar;          /* draw a progress bar on stderr */
  int last_percent; /* last percent drawn */
  int io_error;
} cli_sink;

static int cli_header(void *user, const sim_channels *ch) {
  cli_sink *s = user;
  if (!s->csv) return 0; /* simulation.trajectory false */
  if (traj_pipe_header(s->pipe, ch)) s->io_error = 1;
  return s->io_error;
}

static int cli_sample(void *user, double t, const double *row, int n) {
  cli_sink *s = user;
  if (!s->csv) return 0;
  if (traj_pipe_row(s->pipe, t, row, n)) s->io_error = 1;
  return s->io_error;
}

static int cli_progress(void *user, double t, double frac) {
  cli_sink *s = user;
  if (!s->bar) return 0;
  int pc = (int)floor(frac * 100.0);
  if (pc == s->last_percent) return 0;
  s->last_percent = pc;
  char bar[41];
  int fill = pc * 40 / 100;
  for (int i = 0; i < 40; i++)
    bar[i] = i < fill ? '#' : '.';
  bar[40] = '\0';
  fprintf(stderr, "\r[%s] %3d%%  t = %.1f s", bar, pc, t);
  if (pc >= 100) fputc('\n', stderr);
  return 0;
}

/* Writes the scenario's text to dst; 0 or -1. */
static int write_text(const char *dst, const char *text, size_t len) {
  FILE *f = fopen(dst, "wb");
  int bad = !f || fwrite(text, 1, len, f) != len;
  if (f && fclose(f) != 0) bad = 1;
  return bad ? -1 : 0;
}

static int cmd_run(int argc, char **argv) {
  const char *path = NULL, *out = "out", *report = NULL;
  int quiet = 0;
  for (int i = 1; i < argc; i++) {
    if (strcmp(argv[i], "--help") == 0) {
      printf("usage: aerotether run SCENARIO.json [--out DIR] [--report FILE.html] [--quiet]\n"
             "Simulates the scenario and writes DIR/summary.json (statistics of every channel),\n"
             "DIR/trajectory.csv (t_s, point positions, line end tensions, node positions,\n"
             "element tensions, controller channels) and DIR/scenario.json (the input, for\n"
             "`aerotether render --from DIR`).\n"
             "DIR defaults to ./out. A progress bar is drawn on stderr when it is a terminal.\n"
             "--report FILE writes the run's report: one self-contained printable HTML page\n"
             "(provenance, key figures, warnings, the four views, the main time histories, the\n"
             "scenario), the page GET /v1/runs/{id}/report serves.\n%s",
             exit_help);
      return 0;
    } else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc) {
      out = argv[++i];
    } else if (strcmp(argv[i], "--quiet") == 0) {
      quiet = 1;
    } else if (strcmp(argv[i], "--report") == 0 && i + 1 < argc) {
      report = argv[++i];
    } else if (argv[i][0] == '-' && argv[i][1] != '\0') {
      fprintf(stderr, "aerotether run: unknown option %s (see --help)\n", argv[i]);
      return EXIT_USAGE;
    } else if (!path) {
      path = argv[i];
    } else {
      fprintf(stderr, "aerotether run: one scenario at a time (see --help)\n");
      return EXIT_USAGE;
    }
  }
  if (!path) {
    fprintf(stderr, "usage: aerotether run SCENARIO.json [--out DIR] (see --help)\n");
    return EXIT_USAGE;
  }
  api_scenario *sc = NULL;
  char *text_in = NULL;
  size_t len_in = 0;
  int rc = load_keep(path, &sc, &text_in, &len_in);
  if (rc) return rc;
  if (mkdir_p(out)) {
    fprintf(stderr, "aerotether run: cannot create %s: %s\n", out, strerror(errno));
    api_scenario_free(sc);
    free(text_in);
    return EXIT_IO;
  }
  char csv_path[4096], sum_path[4096], sc_path[4096];
  snprintf(csv_path, sizeof csv_path, "%s/trajectory.csv", out);
  snprintf(sum_path, sizeof sum_path, "%s/summary.json", out);
  snprintf(sc_path, sizeof sc_path, "%s/scenario.json", out);
  int wrc = write_text(sc_path, text_in, len_in); /* what `render --from DIR` draws with */
  free(text_in);
  if (wrc) {
    fprintf(stderr, "aerotether run: cannot write %s: %s\n", sc_path, strerror(errno));
    api_scenario_free(sc);
    return EXIT_IO;
  }
  if (!sc->trajectory) unlink(csv_path); /* simulation.trajectory false: none (not an old one) */
  cli_sink s = {.csv = sc->trajectory ? fopen(csv_path, "w") : NULL,
                .bar = !quiet && isatty(2),
                .last_percent = -1};
  if (s.csv) s.pipe = traj_pipe_new(s.csv);
  if (sc->trajectory && !s.pipe) {
    fprintf(stderr, "aerotether run: cannot write %s: %s\n", csv_path, strerror(errno));
    if (s.csv) fclose(s.csv);
    api_scenario_free(sc);
    return EXIT_IO;
  }
  api_run_sink sink = {&s, cli_header, cli_sample, cli_progress};
  cJSON *summary = NULL;
  sim_error err = {0};
  rc = api_run(sc, &sink, &summary, &err);
  if (s.pipe && traj_pipe_finish(s.pipe)) s.io_error = 1; /* the rows still queued */
  if (s.csv && fclose(s.csv) != 0) s.io_error = 1;
  api_scenario_free(sc);
  if (s.io_error) {
    fprintf(stderr, "aerotether run: write error on %s\n", csv_path);
    cJSON_Delete(summary);
    return EXIT_IO;
  }
  if (rc == SIM_CANCELLED) return EXIT_CANCEL;
  if (rc) {
    if (s.bar) fputc('\n', stderr);
    fprintf(stderr, "aerotether run: simulation failed at t = %.6g s in %s: %s\n", err.t_s,
            err.where, err.message);
    return rc == SIM_EINVAL ? EXIT_INVALID : EXIT_SIM;
  }
  char *text = cJSON_Print(summary);
  cJSON_Delete(summary);
  FILE *f = text ? fopen(sum_path, "w") : NULL;
  int bad = !f || fputs(text, f) == EOF || fputc('\n', f) == EOF;
  if (f && fclose(f) != 0) bad = 1;
  free(text);
  if (bad) {
    fprintf(stderr, "aerotether run: cannot write %s\n", sum_path);
    return EXIT_IO;
  }
  if (!quiet)
    fprintf(stderr, "wrote %s%s%s\n", sum_path, s.csv ? " and " : "", s.csv ? csv_path : "");
  if (report) {
    char msg[400] = "";
    int rrc = report_write_from_dir(out, report, msg, sizeof msg);
    if (rrc) {
      fprintf(stderr, "aerotether run: report: %s\n", msg);
      return EXIT_IO;
    }
    if (msg[0]) fprintf(stderr, "aerotether run: report: %s\n", msg);
    if (!quiet) fprintf(stderr, "wrote %s\n", report);
  }
  return 0;
}

static const char *const statics_help =
    "usage: aerotether statics FILE.json\n"
    "Static equilibrium, printed as JSON. FILE is either\n"
    "  a scenario (points, lines; api/scenario.schema.json): the network statics in the mean\n"
    "    wind by Newton; with a control target, the inverse statics first (the winch lines'\n"
    "    lengths that put the controlled point at the target): positions, lengths, tensions;\n"
    "  or a single-tether request with \"kind\": \"statics\" (api/design.schema.json): trim,\n"
    "    confluence tension and the tether profile over a wind sweep.\n";

/* `statics`/`stability` on a scenario file: fn's JSON on stdout, or its error on stderr. */
/* A scenario analysis (statics, stability) of a scenario's text, printed as JSON. */
static int analysis_text(const char *path, const char *text, size_t len, const char *cmd,
                         int (*fn)(const api_scenario *, cJSON **, sim_error *)) {
  api_scenario *sc = NULL;
  int rc = parse_scenario(path, text, len, &sc);
  if (rc) return rc;
  cJSON *out = NULL;
  sim_error err = {0};
  rc = fn(sc, &out, &err);
  api_scenario_free(sc);
  if (rc) {
    fprintf(stderr, "aerotether %s: %s: %s\n", cmd, err.where, err.message);
    return rc == SIM_EINVAL ? EXIT_INVALID : rc == SIM_ENOMEM ? EXIT_INTERNAL : EXIT_SIM;
  }
  return print_json(out);
}

static int scenario_analysis(const char *path, const char *cmd,
                             int (*fn)(const api_scenario *, cJSON **, sim_error *)) {
  size_t len = 0;
  char *text = read_all(path, &len);
  if (!text) return EXIT_IO;
  int rc = analysis_text(path, text, len, cmd, fn);
  free(text);
  return rc;
}

/* `statics FILE`: dispatches on the content: "kind" -> single tether, else a scenario. */
static int cmd_statics(int argc, char **argv) {
  if (argc != 2 || strcmp(argv[1], "--help") == 0) {
    fprintf(argc == 2 ? stdout : stderr, "%s%s", statics_help, exit_help);
    return argc == 2 ? 0 : EXIT_USAGE;
  }
  size_t len = 0;
  char *text = read_all(argv[1], &len);
  if (!text) return EXIT_IO;
  /* the text is read once (standard input cannot be read twice) and dispatched */
  cJSON *root = cJSON_ParseWithLength(text, len);
  int single = root && cJSON_IsObject(root) && cJSON_GetObjectItemCaseSensitive(root, "kind");
  cJSON_Delete(root);
  int rc = single ? sync_text(argv[1], text, len, api_statics_json)
                  : analysis_text(argv[1], text, len, "statics", api_statics_network);
  free(text);
  return rc;
}

static const char *const stability_help =
    "usage: aerotether stability SCENARIO.json\n"
    "Linear (eigenvalue) stability of a scenario about its static equilibrium in the mean\n"
    "wind (turbulence and gusts ignored, line lengths held), printed as JSON: the equilibrium\n"
    "(as `aerotether statics`), then every mode sorted by real part, largest first:\n"
    "eigenvalue (1/s), frequency (Hz), period (s), damping ratio, time to double or half (s)\n"
    "and the dominant displacement components. \"unstable\": true when a real part exceeds\n"
    "the tolerance (unstable_tolerance_1_s); the exit code is 0 either way.\n";

/* `stability FILE`: the modes about the network statics. */
static int cmd_stability(int argc, char **argv) {
  if (argc != 2 || strcmp(argv[1], "--help") == 0) {
    fprintf(argc == 2 ? stdout : stderr, "%s%s", stability_help, exit_help);
    return argc == 2 ? 0 : EXIT_USAGE;
  }
  return scenario_analysis(argv[1], "stability", api_stability);
}

static int cmd_design(int argc, char **argv) {
  return cmd_sync(argc, argv, api_design_json, design_help);
}

static int cmd_help(int argc, char **argv);

/* The subcommands: `aerotether NAME ...` calls main(argc - 1, argv + 1) (argv[0] is NAME).
 * args and what (one or more lines) are printed by `aerotether help`. */
typedef struct command {
  const char *name;
  const char *args;
  const char *what;
  int (*main)(int argc, char **argv);
} command;

/* `version` and `--version`: the program's version (git describe at build time). */
static int cmd_version(int argc, char **argv) {
  if (argc > 1 && strcmp(argv[1], "--help") == 0) {
    printf("usage: aerotether version (or aerotether --version)\n"
           "Prints the program's version: `git describe --always --dirty` of the tree it was\n"
           "built from (\"unknown\" when built without git). Images, run summaries, /healthz\n"
           "and the X-Aerotether-Version header carry the same string.\n");
    return EXIT_OK;
  }
  printf("aerotether %s\n", api_version());
  return EXIT_OK;
}

static const command commands[] = {
    {"run", "SCENARIO.json [--out DIR]",
     "simulate; write DIR/summary.json, DIR/trajectory.csv\n"
     "and DIR/scenario.json",
     cmd_run},
    {"validate", "SCENARIO.json", "check a scenario, print every error", cmd_validate},
    {"design", "REQUEST.json", "envelope sizing, lift, payload, stresses (JSON)", cmd_design},
    {"statics", "FILE.json",
     "static equilibrium: network scenario (Newton,\n"
     "inverse statics for a target) or single tether",
     cmd_statics},
    {"stability", "SCENARIO.json",
     "eigenvalue stability about the statics in the\n"
     "mean wind: modes, frequencies, damping (JSON)",
     cmd_stability},
    {"render", "SCENARIO.json|--from DIR --view V [--t T] -o FILE.png",
     "off-screen PNG of a run (simulated, or the files\n"
     "of `run --out DIR`): system, profile, track,\n"
     "attitude, error",
     render_cli_main},
    {"batch", "BATCH.json [--out DIR] [--jobs N]",
     "a sweep, Monte Carlo or gain search: table,\n"
     "stats, charts and every run's summary",
     batch_cli_main},
    {"serve", "[options]", "the HTTP service (see aerotether serve --help)", server_serve_main},
    {"version", "", "the program's version (also --version)", cmd_version},
    {"help", "", "this text", cmd_help},
};
enum { N_COMMANDS = (int)(sizeof commands / sizeof commands[0]) };

static void usage_main(FILE *f) {
  fprintf(f, "aerotether - tethered aerostat simulation\n\n"
             "usage: aerotether <command> [options]\n\n"
             "commands:\n");
  for (int i = 0; i < N_COMMANDS; i++) {
    const command *c = &commands[i];
    char head[96];
    snprintf(head, sizeof head, "%s %s", c->name, c->args);
    fprintf(f, "  %-32s", head);
    int fits = strlen(head) < 32; /* else the text starts on the next line */
    for (const char *p = c->what; *p;) {
      size_t n = strcspn(p, "\n");
      if (!fits) fprintf(f, "\n%34s", "");
      fprintf(f, " %.*s", (int)n, p);
      fits = 0;
      p += n + (p[n] == '\n');
    }
    fputc('\n', f);
  }
  fprintf(f, "\naerotether <command> --help for the options of a command.\n%s", exit_help);
}

static int cmd_help(int argc, char **argv) {
  (void)argc;
  (void)argv;
  usage_main(stdout);
  return EXIT_OK;
}

int main(int argc, char **argv) {
  if (argc < 2) {
    usage_main(stderr);
    return EXIT_USAGE;
  }
  const char *cmd = argv[1];
  if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0) return cmd_help(argc - 1, argv + 1);
  if (strcmp(cmd, "--version") == 0) return cmd_version(argc - 1, argv + 1);
  for (int i = 0; i < N_COMMANDS; i++)
    if (strcmp(cmd, commands[i].name) == 0) return commands[i].main(argc - 1, argv + 1);
  fprintf(stderr, "aerotether: unknown command '%s'\n\n", cmd);
  usage_main(stderr);
  return EXIT_USAGE;
}
