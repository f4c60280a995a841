/* tests/test_openapi.c - api/openapi.json checked by real tools (npm packages pinned by
 * tests/package.json and tests/package-lock.json, installed by `make test` with npm ci):
 *   - the Redocly linter (tests/openapi/redocly.yaml: the recommended rules), no errors;
 *   - live responses of the real server validated against the document it serves
 *     (tests/openapi/validate.mjs: Ajv, JSON Schema 2020-12, every event type of a run's
 *     stream included).
 * Without node or the installed packages the tests fail under CI (CI set) and are skipped
 * with a message elsewhere. */
#define _DEFAULT_SOURCE /* mkdtemp */
#include "tests/support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "server/serve.h"

#define REDOCLY "tests/node_modules/.bin/redocly"

/* 1 when node and the packages are there; else fails (CI) or skips. */
static int tools_ready(void) {
  struct stat sb;
  int node = system("node --version >/dev/null 2>&1") == 0;
  int mods = stat(REDOCLY, &sb) == 0 && stat("tests/node_modules/ajv/package.json", &sb) == 0;
  if (node && mods) return 1;
  const char *ci = getenv("CI");
  print_message("    %s: %s\n", ci && *ci ? "FAIL" : "SKIP",
                !node ? "no node (Debian: apt-get install nodejs npm)"
                      : "no tests/node_modules (cd tests && npm ci)");
  if (ci && *ci) fail_msg("the OpenAPI tools are missing under CI");
  return 0;
}

static void test_lint(void **state) {
  (void)state;
  if (!tools_ready()) skip();
  int rc = system(REDOCLY " lint api/openapi.json --config tests/openapi/redocly.yaml "
                          "--format=stylish > /tmp/aerotether-lint.out 2>&1");
  FILE *f = fopen("/tmp/aerotether-lint.out", "r");
  char line[512];
  while (f && fgets(line, sizeof line, f))
    if (strstr(line, "error") || strstr(line, "warning") || strstr(line, "valid"))
      print_message("    %s", line);
  if (f) fclose(f);
  unlink("/tmp/aerotether-lint.out");
  assert_int_equal(rc, 0);
}

static void test_live_responses(void **state) {
  (void)state;
  if (!tools_ready()) skip();
  char dir[64] = "/tmp/aerotether-openapi-XXXXXX";
  assert_non_null(mkdtemp(dir));
  server_config cfg = server_default_config();
  cfg.port = 0;
  cfg.data_dir = dir;
  cfg.workers = 2;
  cfg.http_threads = 2;
  server *srv = NULL;
  char err[256] = "";
  int rc = server_start(&cfg, &srv, err, sizeof err);
  if (rc) print_error("server_start: %s\n", err);
  assert_int_equal(rc, 0);
  char cmd[256];
  snprintf(cmd, sizeof cmd, "node tests/openapi/validate.mjs http://127.0.0.1:%d 2>&1",
           server_port(srv));
  FILE *p = popen(cmd, "r");
  assert_non_null(p);
  char line[1024];
  int fails = 0;
  while (fgets(line, sizeof line, p)) {
    if (strncmp(line, "FAIL", 4) == 0 || strstr(line, " checks, ")) {
      print_message("    %s", line);
      fails += strncmp(line, "FAIL", 4) == 0;
    }
  }
  rc = pclose(p);
  server_stop(srv);
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  assert_int_equal(system(cmd), 0);
  assert_int_equal(fails, 0);
  assert_int_equal(rc, 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_lint),
      cmocka_unit_test(test_live_responses),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
