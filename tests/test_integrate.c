/* tests/test_integrate.c - convergence order of each integrator on a smooth problem. */
#include <math.h>
#include <string.h>

#include "sim/consts.h"
#include "sim/implicit.h"
#include "sim/integrate.h"
#include "sim/rigid.h"
#include "sim/statics.h"
#include "sim/system.h"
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

/* The solve of sim/implicit.h inverts W = I - gamma h A exactly: for random r, W k = r to
 * rounding, W applied from its definition (point masses: the LAR spherical network). */
static void test_ros2_solve_inverts_w(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  const double h = 0.01, gh = SIM_ROS2_GAMMA * h;
  const int n = m->n_state, nf = m->n_free;
  for (int k = 0; k < 3 * nf; k++) /* move off the initial state a little */
    d->y[k] += 1e-3 * sin(1.7 * k);
  sim_derivative(m, d, 0.0, d->y, d->k[4]);
  assert_int_equal(sim_implicit_factor(m, d, h), 0);
  double *r = d->k[0], *k = d->k[1], *w = d->k[2];
  unsigned long long st = 12345;
  double rmax = 0.0;
  for (int i = 0; i < n; i++) {
    st = st * 6364136223846793005ull + 1442695040888963407ull;
    r[i] = (double)(st >> 11) / 9007199254740992.0 - 0.5;
    rmax = fmax(rmax, fabs(r[i]));
  }
  memcpy(k, r, sizeof(double) * (size_t)n);
  sim_implicit_solve(m, d, h, k);
  /* W k: x rows k_x - gh k_v; v rows k_v + gh M^-1 (K k_x + C k_v) */
  for (int i = 0; i < 3 * nf; i++) {
    w[i] = k[i] - gh * k[3 * nf + i];
    w[3 * nf + i] = 0.0;
  }
  for (int e = 0; e < m->n_elements; e++) {
    const double *q = d->imp_el + SIM_IMP_EL * e;
    if (q[3] == 0.0 && q[4] == 0.0) continue;
    const sim_element *el = &d->elements[e];
    const int a = sim_node_carrier(m, el->a), b = sim_node_carrier(m, el->b);
    double ux[3], uv[3];
    for (int j = 0; j < 3; j++) {
      ux[j] = (b >= 0 ? k[3 * b + j] : 0.0) - (a >= 0 ? k[3 * a + j] : 0.0);
      uv[j] = (b >= 0 ? k[3 * nf + 3 * b + j] : 0.0) - (a >= 0 ? k[3 * nf + 3 * a + j] : 0.0);
    }
    const double qx = q[0] * ux[0] + q[1] * ux[1] + q[2] * ux[2];
    const double qv = q[0] * uv[0] + q[1] * uv[1] + q[2] * uv[2];
    for (int j = 0; j < 3; j++) {
      const double f = q[3] * qx * q[j] + q[4] * ux[j] + el->cv * qv * q[j];
      if (a >= 0) w[3 * nf + 3 * a + j] -= f;
      if (b >= 0) w[3 * nf + 3 * b + j] += f;
    }
  }
  double err_max = 0.0;
  for (int i = 0; i < 3 * nf; i++) {
    const double wv = k[3 * nf + i] + gh * d->inv_mass[i / 3] * w[3 * nf + i];
    err_max = fmax(err_max, fabs(w[i] - r[i]));
    err_max = fmax(err_max, fabs(wv - r[3 * nf + i]));
  }
  print_message("ros2 solve: max |W k - r| = %.3g (|r| <= %.3g)\n", err_max, rmax);
  assert_true(err_max < 1e-9 * rmax);
  support_release(m, d);
  tm_free(&def);
}

/* The streamlined LAR from its statics in a 5 m/s wind, the body's rates and the receiver's
 * velocity kicked, integrated for T with it at dt: the final state into out (cap doubles); its
 * size and the body's first state entry (the quaternion) into *ns and *q0. */
static void rigid_run(const sim_integrator_type *it, double dt, double T, double *out, int cap,
                      int *ns, int *q0) {
  sim_system_def def;
  tm_lar_streamlined(&def, 5.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  assert_true(m->n_rigid == 1);
  sim_statics_config sc = sim_default_statics_config();
  sim_statics_report rep;
  sim_error err;
  assert_int_equal(sim_statics_solve(m, d, &sc, &rep, &err), 0);
  const int rn = m->point_node[3]; /* the receiver */
  d->y[3 * m->n_free + 3 * rn + 0] += 0.05;
  d->y[3 * m->n_free + 3 * rn + 1] -= 0.03;
  double *w = d->y + m->rigids[0].y0 + 4; /* body rates (rad/s) */
  w[0] += 0.01;
  w[1] -= 0.02;
  w[2] += 0.005;
  long n = (long)llround(T / dt);
  for (long i = 0; i < n; i++)
    assert_int_equal(it->step(m, d, dt), 0);
  assert_int_equal(d->n_slack, 0);
  assert_true(m->n_state <= cap);
  memcpy(out, d->y, sizeof(double) * (size_t)m->n_state);
  *ns = m->n_state;
  *q0 = m->rigids[0].y0;
  support_release(m, d);
  tm_free(&def);
}

/* ros2 keeps order 2 with a rigid-body hub (6 unknowns in W: the translation of O and a rotation;
 * the quaternion's stage entry k_q = r_q + gamma h Q k_omega): a solve that were not I + O(h) in
 * the body's rows (a wrong scale of r_q or of the rates' right-hand side) would drop the order. */
static void test_ros2_second_order_rigid(void **state) {
  (void)state;
  const double T = 0.4;
  double ref[4096], y[4096];
  int ns, q0;
  rigid_run(&sim_integrator_rk4, 1e-4, T, ref, 4096, &ns, &q0);
  double e[3], eq[3];
  const double dts[3] = {0.004, 0.002, 0.001};
  for (int k = 0; k < 3; k++) {
    rigid_run(&sim_integrator_ros2, dts[k], T, y, 4096, &ns, &q0);
    e[k] = eq[k] = 0.0;
    for (int i = 0; i < ns; i++)
      e[k] = fmax(e[k], fabs(y[i] - ref[i]));
    for (int i = q0; i < q0 + 7; i++) /* the body's quaternion and rates alone */
      eq[k] = fmax(eq[k], fabs(y[i] - ref[i]));
  }
  const double p1 = log2(e[0] / e[1]), p2 = log2(e[1] / e[2]);
  const double pq1 = log2(eq[0] / eq[1]), pq2 = log2(eq[1] / eq[2]);
  print_message("ros2 rigid: errors %.3e %.3e %.3e (order %.3f %.3f); body q, omega %.3e %.3e "
                "%.3e (order %.3f %.3f)\n",
                e[0], e[1], e[2], p1, p2, eq[0], eq[1], eq[2], pq1, pq2);
  assert_true(p2 > 1.7 && p2 < 2.4);
  assert_true(pq2 > 1.7 && pq2 < 2.4);
}

/* ros2's numerical damping of a resolved oscillation: the undamped oscillator at omega h = 0.25 for
 * 10 periods keeps its amplitude to 0.5% (gamma = 1 - 1/sqrt 2: |R| = 1 - 1.4e-5 a step: 0.9964;
 * the other root, 1 + 1/sqrt 2, keeps 4.9% of it: |R| = 0.988 a step; docs/model.md §25). */
static void test_ros2_keeps_a_resolved_oscillation(void **state) {
  (void)state;
  sim_system_def def;
  tm_oscillator(&def, 0.0);
  sim_model *m;
  sim_data *d;
  support_build(&def, &m, &d);
  double M = 1.0 / m->inv_mass[0], k = 1e4 / 10.0, w = sqrt(k / M);
  double zeq = 100.0 - 10.0 - M * def.gravity_m_s2 / k, a0 = fabs(d->y[2] - zeq);
  const double h = 0.25 / w, period = 2.0 * SIM_PI / w;
  const long n = (long)llround(10.0 * period / h);
  assert_true(fabs(d->y[3 * m->n_free + 2]) == 0.0); /* from rest */
  for (long i = 0; i < n; i++)
    assert_int_equal(sim_integrator_ros2.step(m, d, h), 0);
  const double dz = d->y[2] - zeq, vz = d->y[3 * m->n_free + 2];
  const double amax = sqrt(dz * dz + vz * vz / (w * w)); /* the amplitude from the energy */
  print_message("ros2 at omega h = 0.25: amplitude after %ld steps (10 periods) %.6f of the "
                "initial\n",
                n, amax / a0);
  assert_true(amax / a0 > 0.995 && amax / a0 < 1.0 + 1e-9);
  support_release(m, d);
  tm_free(&def);
}

/* A rewound data does not reuse the factor built for its earlier state: one step after
 * sim_data_reset equals one step of a fresh data, bit for bit. */
static void test_ros2_rewind_refactors(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 8, 0.0); /* a taut chain, off its equilibrium (the straight chord, under its
                                  weight): every element taut, so W is reused */
  def.lines[0].length_m = 280.0;
  sim_model *m;
  sim_data *d1, *d2;
  support_build(&def, &m, &d1);
  d2 = sim_data_create(m);
  for (int k = 0; k < 3 * m->n_free; k++) /* another (still taut) state for the first factor */
    d1->y[k] += 0.5 * sin(1.3 * k);
  assert_int_equal(sim_integrator_ros2.step(m, d1, 0.01), 0);
  assert_int_equal(d1->n_slack, 0);
  sim_data_reset(m, d1);
  assert_int_equal(sim_integrator_ros2.step(m, d1, 0.01), 0);
  assert_int_equal(sim_integrator_ros2.step(m, d2, 0.01), 0);
  assert_memory_equal(d1->y, d2->y, sizeof(double) * (size_t)m->n_state);
  sim_data_free(d2);
  support_release(m, d1);
  tm_free(&def);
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
      cmocka_unit_test(test_ros2_solve_inverts_w),
      cmocka_unit_test(test_ros2_second_order_rigid),
      cmocka_unit_test(test_ros2_keeps_a_resolved_oscillation),
      cmocka_unit_test(test_ros2_rewind_refactors),
      cmocka_unit_test(test_find_by_name),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
