/* tests/test_line.c - tether material relations: the damping ratio does what it says. */
#include <math.h>

#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/line.h"
#include "tests/models.h"
#include "tests/support.h"

static void test_damping_coefficient_formula(void **state) {
  (void)state;
  sim_material_def mat = sim_default_material_def();
  /* C_v = 2 zeta sqrt(EA mu_l) */
  assert_rel(sim_line_damping_coefficient(&mat),
             2.0 * 0.017 * sqrt(mat.axial_stiffness_N * mat.mass_per_length_kg_m), 1e-14);
  /* 1.85 cm Plasma: EA = 3.74e10 pi 0.0185^2/4 = 1.0053e7 N, 0.22579 kg/m */
  assert_rel(mat.axial_stiffness_N, 1.00530e7, 1e-4);
  assert_rel(mat.mass_per_length_kg_m, 0.225794, 1e-4);
  assert_rel(sim_line_weight_per_length(&mat, 9.80665), 0.225794 * 9.80665, 1e-4);
}

/* Logarithmic decrement of the damped oscillator: zeta_eff = C_v / (2 sqrt(k M)). */
static void test_damping_gives_the_log_decrement(void **state) {
  (void)state;
  sim_system_def def;
  tm_oscillator(&def, 0.5); /* zeta of the element's own mode; the bob is much heavier */
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  double M = 1.0 / m->inv_mass[0], k = 1e3;
  double cv = sim_line_damping_coefficient(&def.lines[0].material);
  double zeta_eff = cv / (2.0 * sqrt(k * M));
  double zeq = 100.0 - 10.0 - M * def.gravity_m_s2 / k;
  /* record successive maxima of z - zeq */
  double prev = d->y[2] - zeq, peaks[4];
  int np = 0;
  double last_v = 0.0;
  for (long i = 0; i < 200000 && np < 4; i++) {
    sim_integrator_rk4.step(m, d, 1e-4);
    double v = d->y[5];
    if (last_v > 0.0 && v <= 0.0) peaks[np++] = d->y[2] - zeq;
    last_v = v;
  }
  (void)prev;
  assert_int_equal(np, 4);
  double delta = log(peaks[0] / peaks[1]);
  double zeta_meas = delta / sqrt(4.0 * SIM_PI * SIM_PI + delta * delta);
  print_message("damping: expected zeta %.6f, measured %.6f\n", zeta_eff, zeta_meas);
  assert_rel(zeta_meas, zeta_eff, 0.01);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* The AVX2 element kernel (4 elements at a time, the vector air lookup and gather) and the
 * scalar one give bit-identical states: the LAR spherical system in a turbulent wind with a
 * winch moving, and the streamlined 6-DOF body (sim/line.h). Skipped without AVX2. */
static void test_vector_kernel_is_bit_identical(void **state) {
  (void)state;
  for (int c = 0; c < 2; c++) {
    sim_system_def def;
    if (c == 0) {
      tm_lar_spherical(&def, 8.0);
      def.wind.turbulence = sim_default_turbulence_def();
      def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    } else {
      tm_lar_streamlined(&def, 6.0);
    }
    sim_model *m;
    sim_data *dv, *ds;
    support_build(&def, &m, &dv);
    ds = sim_data_create(m);
    if (!sim_model_set_simd(m, 1)) {
      print_message("no AVX2 on this CPU: the scalar kernel only\n");
      sim_data_free(ds);
      support_release(m, dv);
      tm_free(&def);
      return;
    }
    for (int i = 0; i < 3000; i++) {
      sim_model_set_simd(m, 1);
      if (i % 100 == 0)
        sim_data_set_line_length(m, dv, 0, m->lines[0].length_m * (1.0 - 1e-4 * i / 100));
      sim_integrator_rk4.step(m, dv, 1e-3);
      sim_model_set_simd(m, 0);
      if (i % 100 == 0)
        sim_data_set_line_length(m, ds, 0, m->lines[0].length_m * (1.0 - 1e-4 * i / 100));
      sim_integrator_rk4.step(m, ds, 1e-3);
    }
    assert_memory_equal(dv->y, ds->y, sizeof(double) * (size_t)m->n_state);
    assert_memory_equal(dv->elem_tension, ds->elem_tension, sizeof(double) * (size_t)m->n_elements);
    assert_memory_equal(dv->force, ds->force, sizeof(double) * 3 * (size_t)m->n_nodes);
    double moved = 0.0;
    for (int i = 0; i < 3 * m->n_free; i++)
      moved = fmax(moved, fabs(dv->y[i] - m->pos0[i]));
    assert_true(moved > 1e-3); /* something happened */
    sim_data_free(ds);
    support_release(m, dv);
    tm_free(&def);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_vector_kernel_is_bit_identical),
      cmocka_unit_test(test_damping_coefficient_formula),
      cmocka_unit_test(test_damping_gives_the_log_decrement),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
