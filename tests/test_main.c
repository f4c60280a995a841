/* tests/test_main.c - the aerotether command line, run as a user would. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "sim/consts.h"
#include "tests/support.h"

static char tmpdir[64];

static const char *bin(void) {
  const char *b = getenv("AEROTETHER_BIN");
  return b ? b : "build/aerotether";
}

/* Runs "aerotether ARGS" with stdout+stderr to tmpdir/out.txt; returns the exit code. */
static int run(const char *args, char **output) {
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "%s %s >%s/out.txt 2>&1", bin(), args, tmpdir);
  int st = system(cmd);
  char path[512];
  snprintf(path, sizeof path, "%s/out.txt", tmpdir);
  if (output) *output = support_read_file(path, NULL);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void write_file(const char *name, const char *text) {
  char path[512];
  snprintf(path, sizeof path, "%s/%s", tmpdir, name);
  FILE *f = fopen(path, "w");
  assert_non_null(f);
  fputs(text, f);
  fclose(f);
}

static int setup(void **state) {
  (void)state;
  snprintf(tmpdir, sizeof tmpdir, "/tmp/aerotether-cli-XXXXXX");
  return mkdtemp(tmpdir) ? 0 : -1;
}

static int teardown(void **state) {
  (void)state;
  char cmd[300];
  snprintf(cmd, sizeof cmd, "rm -rf %s", tmpdir);
  return system(cmd) == 0 ? 0 : -1;
}

/* The binary does not link the GL stack (render/gl_osmesa.c dlopens libOSMesa at the first
 * render context): validate, run, statics and design start without Mesa and LLVM. */
static void test_gl_not_linked(void **state) {
  (void)state;
  char cmd[600];
  snprintf(cmd, sizeof cmd, "ldd %s >%s/ldd.txt 2>&1", bin(), tmpdir);
  assert_int_equal(system(cmd), 0);
  char path[512];
  snprintf(path, sizeof path, "%s/ldd.txt", tmpdir);
  char *text = support_read_file(path, NULL);
  assert_non_null(text);
  if (strstr(text, "OSMesa") || strstr(text, "LLVM")) print_error("%s", text);
  assert_null(strstr(text, "OSMesa"));
  assert_null(strstr(text, "LLVM"));
  free(text);
}

static void test_help_and_usage_codes(void **state) {
  (void)state;
  char *out = NULL;
  assert_int_equal(run("--help", &out), 0);
  assert_non_null(strstr(out, "run SCENARIO.json"));
  free(out);
  assert_int_equal(run("run --help", &out), 0);
  assert_non_null(strstr(out, "trajectory.csv"));
  free(out);
  assert_int_equal(run("validate --help", NULL), 0);
  assert_int_equal(run("frobnicate", NULL), 2);
  assert_int_equal(run("run", NULL), 2);
  assert_int_equal(run("run a.json --bogus", NULL), 2);
  assert_int_equal(run("run /nonexistent/x.json", NULL), 5);
  /* every command of the table is listed by help and answers --help with exit 0 */
  static const char *const cmds[] = {"run",       "validate", "design", "statics",
                                     "stability", "render",   "serve",  "batch"};
  assert_int_equal(run("help", &out), 0);
  for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
    char line[32], args[64];
    snprintf(line, sizeof line, "\n  %s ", cmds[i]);
    assert_non_null(strstr(out, line));
    snprintf(args, sizeof args, "%s --help", cmds[i]);
    assert_int_equal(run(args, NULL), 0);
  }
  assert_non_null(strstr(out, "Exit codes:\n  0  ok\n"));
  free(out);
}

static void test_validate_reports_every_error(void **state) {
  (void)state;
  write_file("bad.json",
             "{\"points\": [{\"name\": \"a\", \"kind\": \"fixed\", \"position_m\": [0,0,0]},"
             " {\"name\": \"b\", \"position_m\": [0,0,10], \"mass_kg\": -1}],"
             " \"lines\": [{\"name\": \"l\", \"from\": \"a\", \"to\": \"b\", "
             "\"length_m\": 0}], \"simulation\": {\"dt_s\": 0.001, \"bogus\": 1}}");
  char args[1024], *out = NULL;
  snprintf(args, sizeof args, "validate %s/bad.json", tmpdir);
  assert_int_equal(run(args, &out), 3);
  assert_non_null(strstr(out, "/points/1/mass_kg"));
  assert_non_null(strstr(out, "/lines/0/length_m"));
  assert_non_null(strstr(out, "/simulation/bogus"));
  free(out);
  assert_int_equal(run("validate api/examples/lar-spherical.json", &out), 0);
  assert_non_null(strstr(out, "valid"));
  assert_non_null(strstr(out, "output: 3001 rows x "));
  assert_non_null(strstr(out, "a CSV of at most "));
  free(out);
  /* simulation.trajectory false: no trajectory, said so (not "0 rows") */
  write_file("notraj.json",
             "{\"points\": [{\"name\": \"a\", \"kind\": \"fixed\", \"position_m\": [0,0,0]},"
             " {\"name\": \"b\", \"kind\": \"fixed\", \"position_m\": [0,0,10]}],"
             " \"lines\": [{\"name\": \"l\", \"from\": \"a\", \"to\": \"b\", \"length_m\": 10,"
             " \"material\": {\"diameter_m\": 0.006, \"axial_stiffness_N\": 1e6,"
             " \"mass_per_length_kg_m\": 0.02}}],"
             " \"simulation\": {\"dt_s\": 0.001, \"duration_s\": 1, \"trajectory\": false}}");
  snprintf(args, sizeof args, "validate %s/notraj.json", tmpdir);
  int rc = run(args, &out);
  if (rc) print_message("%s\n", out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "output: no trajectory (simulation.trajectory is false)"));
  assert_null(strstr(out, "0 rows"));
  free(out);
}

static void test_run_lar_example_writes_its_files(void **state) {
  (void)state;
  char args[1024];
  snprintf(args, sizeof args, "run api/examples/lar-spherical.json --out %s/lar --quiet", tmpdir);
  char *out = NULL;
  int rc = run(args, &out);
  if (rc != 0) print_message("%s\n", out);
  free(out);
  assert_int_equal(rc, 0);
  char path[512];
  snprintf(path, sizeof path, "%s/lar/summary.json", tmpdir);
  char *text = support_read_file(path, NULL);
  assert_non_null(text);
  cJSON *s = cJSON_Parse(text);
  free(text);
  assert_non_null(s);
  cJSON *ch = cJSON_GetObjectItem(s, "channels");
  cJSON *lt = cJSON_GetObjectItem(ch, "leash.tension_b");
  assert_non_null(lt);
  double mean = cJSON_GetObjectItem(lt, "mean")->valuedouble;
  /* in 5 m/s of wind the leash top carries the net buoyancy and the drag */
  assert_true(mean > 34895.0 && mean < 40000.0);
  cJSON *z = cJSON_GetObjectItem(cJSON_GetObjectItem(ch, "receiver.z"), "mean");
  assert_true(z->valuedouble > 450.0 && z->valuedouble < 510.0);
  double steps = cJSON_GetObjectItem(cJSON_GetObjectItem(s, "run"), "steps")->valuedouble;
  double dur = cJSON_GetObjectItem(cJSON_GetObjectItem(s, "run"), "duration_s")->valuedouble;
  double dt = cJSON_GetObjectItem(cJSON_GetObjectItem(s, "run"), "dt_s")->valuedouble;
  assert_near(steps, dur / dt, 0.5);
  cJSON_Delete(s);
  /* the CSV has the header, one row per sample, and only finite numbers */
  snprintf(path, sizeof path, "%s/lar/trajectory.csv", tmpdir);
  text = support_read_file(path, NULL);
  assert_non_null(text);
  assert_true(strncmp(text, "t_s,winch1.x,", 13) == 0);
  long rows = 0;
  for (char *p = text; *p; p++)
    rows += *p == '\n';
  assert_true(rows > 10);
  assert_null(strstr(text, "nan"));
  assert_null(strstr(text, "inf"));
  free(text);
}

static void test_divergence_exit_code_and_hint(void **state) {
  (void)state;
  write_file("stiff.json",
             "{\"points\": [{\"name\": \"a\", \"kind\": \"fixed\", \"position_m\": [0,0,0]},"
             " {\"name\": \"b\", \"kind\": \"fixed\", \"position_m\": [200,0,200]}],"
             " \"materials\": {\"uhmwpe\": {\"diameter_m\": 0.006, \"axial_stiffness_N\": 1.0575e6,"
             " \"mass_per_length_kg_m\": 0.02375}},"
             " \"lines\": [{\"name\": \"l\", \"from\": \"a\", \"to\": \"b\", \"length_m\": 300,"
             " \"elements\": 30, \"material\": \"uhmwpe\"}],"
             " \"simulation\": {\"dt_s\": 0.05, \"output_dt_s\": 0.05, \"duration_s\": 100,"
             " \"initial\": \"as_given\"}}");
  char args[1024], *out = NULL;
  snprintf(args, sizeof args, "run %s/stiff.json --out %s/stiff --quiet", tmpdir, tmpdir);
  assert_int_equal(run(args, &out), 4);
  assert_non_null(strstr(out, "simulation failed at t ="));
  assert_non_null(strstr(out, "reduce dt_s below"));
  free(out);
  char path[512];
  snprintf(path, sizeof path, "%s/stiff/trajectory.csv", tmpdir);
  char *text = support_read_file(path, NULL);
  assert_non_null(text);
  assert_null(strstr(text, "nan"));
  free(text);
}

/* `stability`: usage and error codes, and the JSON of the LAR streamlined example: stable,
 * modes sorted by real part, each with its derived figures. */
static void test_stability_command(void **state) {
  (void)state;
  assert_int_equal(run("stability", NULL), 2);
  assert_int_equal(run("stability --help", NULL), 0);
  assert_int_equal(run("stability /nonexistent/x.json", NULL), 5);
  write_file("bad.json", "{\"points\": []}");
  char args[1024], *out = NULL;
  snprintf(args, sizeof args, "stability %s/bad.json", tmpdir);
  assert_int_equal(run(args, NULL), 3);
  int rc = run("stability api/examples/lar-streamlined.json", &out);
  if (rc) print_message("%s\n", out);
  assert_int_equal(rc, 0);
  cJSON *o = cJSON_Parse(out);
  free(out);
  assert_non_null(o);
  assert_true(cJSON_IsFalse(cJSON_GetObjectItem(o, "unstable")));
  assert_non_null(cJSON_GetObjectItem(cJSON_GetObjectItem(o, "equilibrium"), "points"));
  cJSON *modes = cJSON_GetObjectItem(o, "modes"), *md;
  assert_true(cJSON_GetArraySize(modes) > 0);
  double prev = INFINITY;
  cJSON_ArrayForEach(md, modes) {
    cJSON *ev = cJSON_GetObjectItem(md, "eigenvalue_1_s");
    double re = cJSON_GetArrayItem(ev, 0)->valuedouble, im = cJSON_GetArrayItem(ev, 1)->valuedouble;
    assert_true(re <= prev);
    assert_true(im >= 0.0); /* a conjugate pair once */
    prev = re;
    if (im > 0.0)
      assert_rel(cJSON_GetObjectItem(md, "period_s")->valuedouble, 2.0 * SIM_PI / im, 1e-12);
    if (re < 0.0)
      assert_rel(cJSON_GetObjectItem(md, "time_to_half_s")->valuedouble, log(2.0) / -re, 1e-12);
    assert_non_null(
        cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(md, "shape"), 0), "dof"));
  }
  cJSON_Delete(o);
}

/* `run --out a/b/c` creates the missing folders (and refuses a path through a file);
 * `statics -` reads standard input once, for a scenario and for a single-tether request. */
static void test_out_parents_and_statics_stdin(void **state) {
  (void)state;
  write_file("tiny.json",
             "{\"points\":[{\"name\":\"g\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"
             "{\"name\":\"b\",\"kind\":\"free\",\"position_m\":[0,0,100],\"mass_kg\":50,"
             "\"role\":\"aerostat\",\"body\":{\"diameter_m\":6,\"net_buoyancy_N\":600}}],"
             "\"lines\":[{\"name\":\"t\",\"from\":\"g\",\"to\":\"b\",\"length_m\":100}],"
             "\"simulation\":{\"duration_s\":1,\"dt_s\":0.001}}");
  char args[1024];
  snprintf(args, sizeof args, "run %s/tiny.json --out %s/deep/a/b --quiet", tmpdir, tmpdir);
  char *out = NULL;
  int rc = run(args, &out);
  if (rc) print_message("%s\n", out);
  free(out);
  assert_int_equal(rc, 0);
  char path[512];
  snprintf(path, sizeof path, "%s/deep/a/b/summary.json", tmpdir);
  char *text = support_read_file(path, NULL);
  assert_non_null(text);
  free(text);
  snprintf(args, sizeof args, "run %s/tiny.json --out %s/tiny.json/x --quiet", tmpdir, tmpdir);
  assert_int_equal(run(args, NULL), 5); /* through a file: an I/O error */

  snprintf(args, sizeof args, "statics - < %s/tiny.json", tmpdir);
  rc = run(args, &out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "\"method\""));
  free(out);
  rc = run("statics - < api/examples/adrde-2000m3-statics.json", &out);
  assert_int_equal(rc, 0);
  assert_non_null(strstr(out, "statics_result"));
  free(out);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_gl_not_linked),
      cmocka_unit_test(test_help_and_usage_codes),
      cmocka_unit_test(test_validate_reports_every_error),
      cmocka_unit_test(test_run_lar_example_writes_its_files),
      cmocka_unit_test(test_divergence_exit_code_and_hint),
      cmocka_unit_test(test_stability_command),
      cmocka_unit_test(test_out_parents_and_statics_stdin),
  };
  return cmocka_run_group_tests(tests, setup, teardown);
}
