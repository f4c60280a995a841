#include "tests/support.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/scenario.h"
#include "sim/system.h"

void support_assert_near(double a, double b, double tol, const char *sa, const char *sb,
                         const char *file, int line) {
  if (fabs(a - b) <= tol) return;
  print_error("%s = %.10g and %s = %.10g differ by %.3g > tolerance %.3g\n", sa, a, sb, b,
              fabs(a - b), tol);
  _fail(file, line);
}

char *support_read_file(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  if (fseek(f, 0, SEEK_END) != 0) {
    fclose(f);
    return NULL;
  }
  long n = ftell(f);
  rewind(f);
  char *buf = n >= 0 ? malloc((size_t)n + 1) : NULL;
  if (buf && fread(buf, 1, (size_t)n, f) != (size_t)n) {
    free(buf);
    buf = NULL;
  }
  fclose(f);
  if (buf) {
    buf[n] = '\0';
    if (len) *len = (size_t)n;
  }
  return buf;
}

void support_assert_same_file(const char *a, const char *b) {
  size_t la = 0, lb = 0;
  char *x = support_read_file(a, &la), *y = support_read_file(b, &lb);
  assert_non_null(x);
  assert_non_null(y);
  assert_int_equal(la, lb);
  assert_memory_equal(x, y, la);
  free(x);
  free(y);
}

FILE *support_temp_file(char *path, const char *what, const char *mode) {
  snprintf(path, 64, "/tmp/aerotether-%s-XXXXXX", what);
  int fd = mkstemp(path);
  assert_true(fd >= 0);
  FILE *f = fdopen(fd, mode);
  assert_non_null(f);
  return f;
}

void support_build(const sim_system_def *def, sim_model **m, sim_data **d) {
  sim_error err;
  int rc = sim_model_create(def, m, &err);
  if (rc) print_error("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  *d = sim_data_create(*m);
  assert_non_null(*d);
}

void support_release(sim_model *m, sim_data *d) {
  sim_data_free(d);
  sim_model_free(m);
}

cJSON *support_load_json(const char *path) {
  size_t len = 0;
  char *text = support_read_file(path, &len);
  if (!text) print_error("cannot read %s\n", path);
  assert_non_null(text);
  cJSON *j = cJSON_ParseWithLength(text, len);
  free(text);
  assert_non_null(j);
  return j;
}

api_scenario *support_parse_doc(const cJSON *doc) {
  char *text = cJSON_PrintUnformatted(doc);
  assert_non_null(text);
  api_scenario *sc = NULL;
  api_errors e;
  int rc = api_scenario_parse(text, strlen(text), &sc, &e);
  for (int i = 0; rc && i < e.n; i++)
    print_error("%s: %s\n", e.items[i].pointer, e.items[i].message);
  free(text);
  assert_int_equal(rc, 0);
  return sc;
}

const char *support_loadavg(void) {
  static char buf[64];
  snprintf(buf, sizeof buf, "?");
  FILE *f = fopen("/proc/loadavg", "r");
  if (!f) return buf;
  double a, b, c;
  if (fscanf(f, "%lf %lf %lf", &a, &b, &c) == 3)
    snprintf(buf, sizeof buf, "%.2f %.2f %.2f", a, b, c);
  fclose(f);
  return buf;
}

static int cmp_double(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

void support_sort(double *v, int n) {
  qsort(v, (size_t)n, sizeof *v, cmp_double);
}

double support_median(double *v, int n) {
  support_sort(v, n);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void support_expect_body_error(const char *path, int point, const char *key, const char *value,
                               const char *pointer, const char *fragment) {
  cJSON *doc = support_load_json(path);
  cJSON *body =
      cJSON_GetObjectItem(cJSON_GetArrayItem(cJSON_GetObjectItem(doc, "points"), point), "body");
  assert_non_null(body);
  cJSON *v = cJSON_Parse(value);
  assert_non_null(v);
  if (cJSON_GetObjectItem(body, key))
    cJSON_ReplaceItemInObject(body, key, v);
  else
    cJSON_AddItemToObject(body, key, v);
  char *text = cJSON_PrintUnformatted(doc);
  api_scenario *s = NULL;
  api_errors e;
  assert_int_equal(api_scenario_parse(text, strlen(text), &s, &e), -1);
  int hit = 0;
  for (int k = 0; k < e.n; k++) {
    print_message("    %s: %s\n", e.items[k].pointer, e.items[k].message);
    hit |= strcmp(e.items[k].pointer, pointer) == 0 && strstr(e.items[k].message, fragment) != NULL;
  }
  assert_true(hit);
  free(text);
  cJSON_Delete(doc);
}

api_scenario *support_lar_turbulent(double dt_s, int turbulence, const char *integrator,
                                    int tether_elements, double duration_s) {
  cJSON *doc = support_load_json("api/examples/lar-spherical-turbulent.json");
  cJSON *sim = cJSON_GetObjectItemCaseSensitive(doc, "simulation");
  cJSON_ReplaceItemInObjectCaseSensitive(sim, "duration_s", cJSON_CreateNumber(duration_s));
  if (integrator)
    cJSON_ReplaceItemInObjectCaseSensitive(sim, "integrator", cJSON_CreateString(integrator));
  if (tether_elements > 0) {
    cJSON *l;
    cJSON_ArrayForEach(l, cJSON_GetObjectItemCaseSensitive(doc, "lines")) {
      if (strncmp(cJSON_GetObjectItemCaseSensitive(l, "name")->valuestring, "tether", 6) == 0)
        cJSON_ReplaceItemInObjectCaseSensitive(l, "elements", cJSON_CreateNumber(tether_elements));
    }
  }
  cJSON_DeleteItemFromObjectCaseSensitive(sim, "dt_s");
  if (dt_s > 0.0)
    cJSON_AddNumberToObject(sim, "dt_s", dt_s);
  else
    cJSON_AddStringToObject(sim, "dt_s", "auto");
  if (!turbulence)
    cJSON_DeleteItemFromObjectCaseSensitive(
        cJSON_GetObjectItemCaseSensitive(cJSON_GetObjectItemCaseSensitive(doc, "environment"),
                                         "wind"),
        "turbulence");
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  return sc;
}
