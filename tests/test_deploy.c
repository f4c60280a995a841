/* tests/test_deploy.c - deploy/: the container image's package lists, checked without a
 * container engine (tests/deploy/check_image_deps.sh): every shared library the binary
 * links comes from a package the runtime stage installs, and the build stage has every
 * -dev package of the Makefile. */
#include "tests/support.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

static void test_runtime_image_covers_ldd(void **state) {
  (void)state;
  const char *bin = getenv("AEROTETHER_BIN");
  char cmd[512];
  snprintf(cmd, sizeof cmd,
           "sh tests/deploy/check_image_deps.sh %s deploy/Dockerfile Makefile 2>&1",
           bin ? bin : "build/aerotether");
  FILE *p = popen(cmd, "r");
  assert_non_null(p);
  char line[512];
  int ok = 0, missing = 0;
  while (fgets(line, sizeof line, p)) {
    if (strncmp(line, "ok ", 3) == 0) {
      ok++;
      continue;
    }
    print_message("      %s", line); /* the MISSING lines and the verdict */
    missing += strncmp(line, "MISSING", 7) == 0;
  }
  int st = pclose(p);
  assert_int_equal(missing, 0);
  assert_true(ok >= 10); /* the binary links at least the design card's libraries */
  assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 0);
}

/* Every deploy file that makes the service listen beyond loopback also gives it a token
 * (the server refuses to start otherwise, so a file without one would not start). */
static void test_deploy_files_bind_with_token(void **state) {
  (void)state;
  static const char *const files[] = {"deploy/Dockerfile", "deploy/aerotether.service"};
  for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
    char *t = support_read_file(files[i], NULL);
    assert_non_null(t);
    int open_bind = strstr(t, "\"--bind\", \"0.0.0.0\"") || strstr(t, "--bind 0.0.0.0");
    int token = strstr(t, "--token-file") != NULL;
    print_message("      %s: %s%s\n", files[i], open_bind ? "binds 0.0.0.0" : "binds loopback",
                  token ? ", token file" : "");
    assert_true(!open_bind || token);
    free(t);
  }
  /* the compose file and the manifest run the image, which brings its token option: they
   * must provide the secret it reads */
  char *c = support_read_file("deploy/compose.yaml", NULL);
  char *k = support_read_file("deploy/k8s/aerotether.yaml", NULL);
  assert_non_null(c);
  assert_non_null(k);
  assert_non_null(strstr(c, "aerotether_token"));
  assert_non_null(strstr(k, "mountPath: /run/secrets"));
  free(c);
  free(k);
}

/* deploy/compose.yaml, deploy/nginx.conf and the deploy/k8s manifests pass the structural lint
 * (tools/lint_deploy.py: no container engine or cluster needed), and the lint catches each
 * of its known breaks (--self-test mutates the files in memory). */
static void test_deploy_lint(void **state) {
  (void)state;
  assert_int_equal(system("python3 tools/lint_deploy.py"), 0);
  assert_int_equal(system("python3 tools/lint_deploy.py --self-test"), 0);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_deploy_lint),
      cmocka_unit_test(test_runtime_image_covers_ldd),
      cmocka_unit_test(test_deploy_files_bind_with_token),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
