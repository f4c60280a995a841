/* tests/test_integrate.c - convergence order of each integrator on a smooth problem. */
#include <math.h>
#include <string.h>

#include "sim/integrate.h"
#include "tests/models.h"
#include "tests/support.h"

/* |z(T) - exact| for the undamped oscillator integrated with dt. */
static double oscillator_error(const sim_integrator_type *it, double dt) {
  sim_system_def def;
  tm_oscillator(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  double M = 1.0 / m->inv_mass[0], k = 1e4 / 10.0, w = sqrt(k / M);
  double zeq = 100.0 - 10.0 - M * def.gravity_m_s2 / k;
  double a0 = d->y[2] - zeq;
  const double T = 2.0;
  long n = (long)llround(T / dt);
  for (long i = 0; i < n; i++)
    it->step(m, d, dt);
  double e = fabs(d->y[2] - (zeq + a0 * cos(w * T)));
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
  return e;
}

static void check_order(const sim_integrator_type *it, double dt, double lo, double hi) {
  double e1 = oscillator_error(it, dt), e2 = oscillator_error(it, dt / 2),
         e3 = oscillator_error(it, dt / 4);
  double p1 = log2(e1 / e2), p2 = log2(e2 / e3);
  print_message("%-20s errors %.3e %.3e %.3e  observed order %.3f %.3f\n", it->name, e1, e2, e3, p1,
                p2);
  assert_true(p2 > lo && p2 < hi);
  assert_true(p1 > lo - 0.2 && p1 < hi + 0.2);
}

static void test_rk4_fourth_order(void **state) {
  (void)state;
  check_order(&sim_integrator_rk4, 0.02, 3.8, 4.2);
}

static void test_ros2_second_order(void **state) {
  (void)state;
  check_order(&sim_integrator_ros2, 0.005, 1.8, 2.2);
}

static void test_euler_first_order(void **state) {
  (void)state;
  check_order(&sim_integrator_euler, 0.002, 0.9, 1.1);
}

static void test_semi_implicit_euler_first_order(void **state) {
  (void)state;
  check_order(&sim_integrator_semi_implicit_euler, 0.002, 0.9, 1.1);
}

static void test_find_by_name(void **state) {
  (void)state;
  for (int i = 0; sim_integrators[i]; i++)
    assert_ptr_equal(sim_integrator_find(sim_integrators[i]->name), sim_integrators[i]);
  assert_null(sim_integrator_find("rk45"));
  assert_ptr_equal(sim_integrator_find("rk4"), &sim_integrator_rk4);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_rk4_fourth_order),
      cmocka_unit_test(test_euler_first_order),
      cmocka_unit_test(test_semi_implicit_euler_first_order),
      cmocka_unit_test(test_ros2_second_order),
      cmocka_unit_test(test_find_by_name),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
