/* tests/support.h - helpers shared by the cmocka test files. */
#ifndef TESTS_SUPPORT_H
#define TESTS_SUPPORT_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <cmocka.h>

/* Asserts |a - b| <= tol, printing the values and the named tolerance on failure. */
#define assert_near(a, b, tol) support_assert_near((a), (b), (tol), #a, #b, __FILE__, __LINE__)
/* Asserts |a - b| <= rel |b|. */
#define assert_rel(a, b, rel)                                                                      \
  support_assert_near((a), (b), (rel)*fabs((double)(b)), #a, #b, __FILE__, __LINE__)

void support_assert_near(double a, double b, double tol, const char *sa, const char *sb,
                         const char *file, int line);

/* Reads a whole file into a new NUL-terminated buffer; NULL if it cannot. */
char *support_read_file(const char *path, size_t *len);
/* Asserts that the files at a and b hold the same bytes. */
void support_assert_same_file(const char *a, const char *b);
/* A new temporary file /tmp/aerotether-<what>-XXXXXX (its name into path, 64 bytes) opened
 * with mode; asserts success. */
FILE *support_temp_file(char *path, const char *what, const char *mode);

struct sim_system_def;
struct sim_model;
struct sim_data;
struct cJSON;
struct api_scenario;

/* Compiles def and creates its data, asserting success (the model error is printed). */
void support_build(const struct sim_system_def *def, struct sim_model **m, struct sim_data **d);
/* Frees what support_build made. */
void support_release(struct sim_model *m, struct sim_data *d);
/* The JSON document in the file at path, asserting that it reads and parses. */
struct cJSON *support_load_json(const char *path);
/* A scenario from a JSON document, asserting that it is valid (its errors are printed). */
struct api_scenario *support_parse_doc(const struct cJSON *doc);
/* api/examples/lar-spherical-turbulent.json for duration_s (s) at dt_s (s; <= 0: "auto"), with or
 * without its turbulence, with the integrator named (NULL: the example's) and tether_elements
 * elements per tether (0: as is): the benches' reference scenario. Asserts that it parses. */
struct api_scenario *support_lar_turbulent(double dt_s, int turbulence, const char *integrator,
                                           int tether_elements, double duration_s);
/* One bad value in an example's body: member key of points[point].body of the scenario in
 * the file at path is set to the JSON text value (replaced, or added), and the scenario must
 * fail with an error at pointer whose message contains fragment (every error is printed). */
void support_expect_body_error(const char *path, int point, const char *key, const char *value,
                               const char *pointer, const char *fragment);

/* The batch tests' scenario up to its "simulation" object: a balloon (20 kg, 3 m, net
 * buoyancy 800 N, seed 3) on one 100 m tether of 4 elements in a 5 m/s constant wind with von
 * Karman turbulence; the test appends "\"simulation\":{...}}". It has no '%' (a printf
 * format may hold it). */
#define SUPPORT_BALLOON_HEAD                                                                       \
  "{\"name\":\"balloon\",\"seed\":3,\"points\":["                                                  \
  "{\"name\":\"anchor\",\"kind\":\"fixed\",\"position_m\":[0,0,0]},"                               \
  "{\"name\":\"balloon\",\"position_m\":[0,0,100],\"mass_kg\":20,"                                 \
  "\"body\":{\"diameter_m\":3,\"net_buoyancy_N\":800}}],"                                          \
  "\"lines\":[{\"name\":\"tether\",\"from\":\"anchor\",\"to\":\"balloon\",\"length_m\":100,"       \
  "\"elements\":4}],"                                                                              \
  "\"environment\":{\"wind\":{\"profile\":\"constant\",\"speed_m_s\":5,"                           \
  "\"turbulence\":{\"model\":\"von_karman\"}}},"

/* The machine's load averages ("1.23 0.98 0.50"), for timing figures; a static buffer. */
const char *support_loadavg(void);

/* Sorts v[0..n-1] ascending (timings; NaN-free), and the median of the sorted v (n >= 1). */
void support_sort(double *v, int n);
double support_median(double *v, int n); /* sorts v */

#endif
