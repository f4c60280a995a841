/* tests/test_statics.c - network statics: relaxation, Newton, inverse statics, failures. */
#include <math.h>
#include <string.h>
#include <time.h>

#include "sim/consts.h"

#include "sim/integrate.h"
#include "sim/rigid.h"
#include "sim/statics.h"
#include "tests/models.h"
#include "tests/support.h"

static void test_relax_converges_from_a_straight_start(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 8.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  sim_relax_report rr;
  assert_int_equal(sim_statics_relax(m, d, &rc, &rr, &err), 0);
  print_message("LAR 8 m/s: %ld iterations, residual %.3e N of %.3e N\n", rr.iterations,
                rr.residual_N, rr.force_scale_N);
  assert_true(rr.residual_N <= rc.tol_rel * rr.force_scale_N);
  /* the result is a rest state: every free node's net force is tiny */
  for (int n = 0; n < m->n_free; n++) {
    const double *f = d->force + 3 * n;
    assert_true(sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]) <=
                2.0 * rc.tol_rel * rr.force_scale_N);
    assert_true(d->y[3 * m->n_free + 3 * n] == 0.0);
  }
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static void test_relax_reports_no_equilibrium(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  def.n_lines = 3; /* drop the leash: the aerostat floats away, nothing holds it */
  def.points[4].added_mass_kg = 0.0;
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  rc.max_iter = 20000;
  memset(&err, 0, sizeof err);
  int r = sim_statics_relax(m, d, &rc, NULL, &err);
  assert_int_equal(r, SIM_ENOCONVERGE);
  /* the reason is stated: no equilibrium within the iterations, or a diverging force */
  assert_true(strstr(err.message, "no equilibrium") || strstr(err.message, "diverged"));
  assert_string_equal(err.where, "statics");
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static double now_s(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Newton from the straight-chord start agrees with relaxation and is fast. */
static void test_newton_lar_matches_relaxation(void **state) {
  (void)state;
  const double winds[] = {0.0, 5.0, 10.0};
  for (int w = 0; w < 3; w++) {
    sim_system_def def;
    tm_lar_spherical(&def, winds[w]);
    sim_model *m = NULL;
    sim_error err;
    assert_int_equal(sim_model_create(&def, &m, &err), 0);
    sim_data *dn = sim_data_create(m), *dr = sim_data_create(m);
    sim_statics_config sc = sim_default_statics_config();
    sim_statics_report rep;
    double t0 = now_s();
    int rc = sim_statics_solve(m, dn, &sc, &rep, &err);
    double wall = now_s() - t0;
    if (rc) print_message("%s: %s\n", err.where, err.message);
    assert_int_equal(rc, 0);
    print_message("LAR %.0f m/s: %s, %d Newton iterations, %d evaluations, residual %.2e N of "
                  "%.2e N, %.2f ms\n",
                  winds[w], sim_statics_method_names[rep.method], rep.newton_iterations,
                  rep.evaluations, rep.residual_N, rep.force_scale_N, 1e3 * wall);
    assert_int_equal(rep.method, SIM_STATICS_NEWTON);
    assert_true(rep.residual_N <= sc.tol_rel * rep.force_scale_N);
    assert_true(wall < 0.25); /* "well under a second"; a few ms measured */
    sim_relax_config rc2 = sim_default_relax_config();
    rc2.tol_rel = 1e-10;
    assert_int_equal(sim_statics_relax(m, dr, &rc2, NULL, &err), 0);
    double dmax = 0.0;
    for (int i = 0; i < 3 * m->n_free; i++)
      dmax = fmax(dmax, fabs(dn->y[i] - dr->y[i]));
    print_message("  |x_newton - x_relax| <= %.2e m\n", dmax);
    assert_true(dmax < 1e-4);
    for (int l = 0; l < m->n_lines; l++)
      assert_rel(sim_line_end_tension(m, dn, l, 0), sim_line_end_tension(m, dr, l, 0), 1e-6);
    sim_data_free(dn);
    sim_data_free(dr);
    sim_model_free(m);
    tm_free(&def);
  }
}

#define AGREE_POS_REL 0.005           /* statics vs dynamic steady state: positions (issue) */
#define AGREE_POS_M   0.05            /* ... or 5 cm, whichever is larger (m) */
#define AGREE_PITCH   (0.1 * SIM_DEG) /* ... pitch (rad) */
#define AGREE_TEN_REL 0.005           /* ... line tensions (-) */
#define AGREE_RUN_S   400.0           /* length of the dynamic run (s), RK4 at 2 ms */

/* The trimmed LAR streamlined system in a steady 5 m/s wind: the network statics with the
 * body's attitude as unknowns and a long dynamic run (started from the positions' equilibrium
 * at the given 4 deg attitude, damped by the hull, fins and tether) agree (issue 5). */
static void test_statics_rigid_attitude_matches_dynamics(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_streamlined(&def, 5.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *ds = sim_data_create(m), *dd = sim_data_create(m);
  sim_statics_config sc = sim_default_statics_config();
  sim_statics_report rep;
  double t0 = now_s();
  int rc = sim_statics_solve(m, ds, &sc, &rep, &err);
  double wall = now_s() - t0;
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  print_message("LAR streamlined statics: %s, %d Newton iterations, %d evaluations, residual "
                "%.2e N of %.2e N, %.1f ms; psi %.3f theta %.4f phi %.4f deg\n",
                sim_statics_method_names[rep.method], rep.newton_iterations, rep.evaluations,
                rep.residual_N, rep.force_scale_N, 1e3 * wall, ds->rigid_out[0] / SIM_DEG,
                ds->rigid_out[1] / SIM_DEG, ds->rigid_out[2] / SIM_DEG);
  assert_int_equal(rep.method, SIM_STATICS_NEWTON);
  assert_true(rep.residual_N <= sc.tol_rel * rep.force_scale_N);
  /* the moment about O vanishes too */
  double mo = 0.0;
  for (int j = 0; j < 3; j++)
    mo = fmax(mo, fabs(ds->rigid_moment[j]));
  assert_true(mo / m->rigids[0].hull.length_m <= 2.0 * sc.tol_rel * rep.force_scale_N);
  /* the dynamic run */
  sim_statics_config hold = sc;
  hold.hold_attitude = 1;
  assert_int_equal(sim_statics_solve(m, dd, &hold, NULL, &err), 0);
  print_message("  attitude held: theta %.4f deg\n", dd->rigid_out[1] / SIM_DEG);
  assert_true(fabs(dd->rigid_out[1] - ds->rigid_out[1]) > AGREE_PITCH); /* it matters */
  const double dt = 2e-3;
  while (dd->t < AGREE_RUN_S - 0.5 * dt)
    sim_integrator_rk4.step(m, dd, dt);
  sim_update_outputs(m, dd);
  assert_int_equal(sim_check_state(m, dd, &err), 0);
  double pe = 0.0;
  for (int n = 0; n < m->n_free; n++) {
    const double *a = ds->y + 3 * n, *b = dd->y + 3 * n;
    double e = sqrt(pow(a[0] - b[0], 2) + pow(a[1] - b[1], 2) + pow(a[2] - b[2], 2));
    double r = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    pe = fmax(pe, e);
    assert_true(e <= fmax(AGREE_POS_M, AGREE_POS_REL * r));
  }
  double dth = fabs(ds->rigid_out[1] - dd->rigid_out[1]);
  double dpsi = fabs(remainder(ds->rigid_out[0] - dd->rigid_out[0], 2.0 * SIM_PI));
  double dphi = fabs(ds->rigid_out[2] - dd->rigid_out[2]);
  double te = 0.0;
  for (int l = 0; l < m->n_lines; l++)
    for (int end = 0; end < 2; end++) {
      double a = sim_line_end_tension(m, ds, l, end), b = sim_line_end_tension(m, dd, l, end);
      te = fmax(te, fabs(a - b) / a);
      assert_rel(b, a, AGREE_TEN_REL);
    }
  print_message("  vs %.0f s dynamic run: positions %.3e m, pitch %.2e deg (psi %.2e, phi "
                "%.2e deg), tensions %.2e relative\n",
                AGREE_RUN_S, pe, dth / SIM_DEG, dpsi / SIM_DEG, dphi / SIM_DEG, te);
  assert_true(dth <= AGREE_PITCH);
  sim_data_free(ds);
  sim_data_free(dd);
  sim_model_free(m);
  tm_free(&def);
}

/* A rough start: everything piled 50 m off; lines partly slack. Newton (with its
 * relaxation fallback) still finds the equilibrium. */
static void test_newton_from_rough_start(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 8.0);
  def.points[3].pos_m[0] = 60.0;
  def.points[3].pos_m[1] = -40.0;
  def.points[3].pos_m[2] = 420.0;
  def.points[4].pos_m[0] = 80.0;
  def.points[4].pos_m[2] = 430.0; /* aerostat beside the receiver, leash slack */
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_statics_report rep;
  sim_statics_config sc = sim_default_statics_config();
  int rc = sim_statics_solve(m, d, &sc, &rep, &err);
  if (rc) print_message("%s\n", err.message);
  assert_int_equal(rc, 0);
  print_message("rough start: %s, %d Newton + %ld relaxation iterations, residual %.2e N\n",
                sim_statics_method_names[rep.method], rep.newton_iterations, rep.relax_iterations,
                rep.residual_N);
  assert_true(rep.residual_N <= sc.tol_rel * rep.force_scale_N);
  const double *pa = sim_point_pos(m, d, 4), *pr = sim_point_pos(m, d, 3);
  assert_true(pa[2] > pr[2] + 20.0); /* the aerostat flies above the receiver */
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static void test_newton_reports_no_equilibrium(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  def.n_lines = 3; /* no leash: the aerostat floats away */
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_statics_config sc = sim_default_statics_config();
  sc.relax.max_iter = 20000;
  memset(&err, 0, sizeof err);
  assert_int_equal(sim_statics_solve(m, d, &sc, NULL, &err), SIM_ENOCONVERGE);
  print_message("%s\n", err.message);
  assert_non_null(strstr(err.message, "no static equilibrium"));
  assert_non_null(strstr(err.message, "aerostat"));
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* Inverse statics: the receiver within 1 mm of the target (000 eq 21, R = 500 m), still air
 * and 10 m/s, zenith 0-60 deg, at several azimuths. */
static void test_inverse_places_receiver(void **state) {
  (void)state;
  const double winds[] = {0.0, 10.0};
  double worst = 0.0, tmax = 0.0;
  for (int w = 0; w < 2; w++) {
    sim_system_def def;
    tm_lar_spherical(&def, winds[w]);
    sim_model *m = NULL;
    sim_error err;
    assert_int_equal(sim_model_create(&def, &m, &err), 0);
    sim_data *d = sim_data_create(m);
    for (int za = 0; za <= 60; za += 20)
      for (int az = 0; az < 360; az += za == 0 ? 360 : 150) {
        sim_inverse_config ic = sim_default_inverse_config();
        ic.point = 3;
        ic.n_lines = 3;
        for (int i = 0; i < 3; i++)
          ic.lines[i] = i;
        double th = za * SIM_DEG, ph = az * SIM_DEG;
        ic.target_m[0] = 500.0 * cos(ph) * sin(th);
        ic.target_m[1] = 500.0 * sin(ph) * sin(th);
        ic.target_m[2] = 500.0 * cos(th);
        double L[3];
        sim_inverse_report ir;
        double t0 = now_s();
        int rc = sim_statics_inverse(m, d, &ic, L, &ir, &err);
        double wall = now_s() - t0;
        if (rc) print_message("%s: %s\n", err.where, err.message);
        assert_int_equal(rc, 0);
        const double *p = sim_point_pos(m, d, 3);
        double e = sqrt(pow(p[0] - ic.target_m[0], 2) + pow(p[1] - ic.target_m[1], 2) +
                        pow(p[2] - ic.target_m[2], 2));
        print_message("U %2.0f za %2d az %3d: L = %.3f %.3f %.3f m, error %.2e m, %d iterations, "
                      "%d solves, %.1f ms\n",
                      winds[w], za, az, L[0], L[1], L[2], e, ir.iterations, ir.forward_solves,
                      1e3 * wall);
        assert_true(e <= 1e-3); /* named tolerance: 1 mm */
        assert_true(d->n_slack == 0);
        worst = fmax(worst, e);
        tmax = fmax(tmax, wall);
      }
    sim_data_free(d);
    sim_model_free(m);
    tm_free(&def);
  }
  print_message("inverse statics: worst error %.2e m, slowest %.1f ms\n", worst, 1e3 * tmax);
}

static void test_inverse_reports_unreachable(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_inverse_config ic = sim_default_inverse_config();
  ic.point = 3;
  ic.n_lines = 3;
  for (int i = 0; i < 3; i++)
    ic.lines[i] = i;
  ic.target_m[0] = 3000.0; /* far outside the winch triangle at ground level */
  ic.target_m[2] = 20.0;
  ic.statics.relax.max_iter = 20000;
  memset(&err, 0, sizeof err);
  int rc = sim_statics_inverse(m, d, &ic, NULL, NULL, &err);
  print_message("%s\n", err.message);
  assert_true(rc == SIM_ENOCONVERGE);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* The cancel hook: a counter that says stop at its n-th poll. */
typedef struct stop_after {
  int polls, stop_at;
} stop_after;

static int stop_after_n(void *u) {
  stop_after *s = u;
  return ++s->polls >= s->stop_at;
}

/* Relaxation, Newton (Jacobian, LU) and their fallbacks poll the sim_cancel hook and give
 * up with SIM_CANCELLED within milliseconds of work: a 400-element tether whose full
 * statics costs tens of seconds stops after its 3rd poll. Without the hook it would run on. */
static void test_statics_cancel_hook(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 400, 10.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  for (int which = 0; which < 3; which++) { /* relax; Newton; relaxation-only solve */
    stop_after sa = {0, 3};
    sim_data_reset(m, d);
    memset(&err, 0, sizeof err);
    double t0 = now_s();
    int rc;
    if (which == 0) {
      sim_relax_config rc0 = sim_default_relax_config();
      rc0.cancel = (sim_cancel){.stop = stop_after_n, .user = &sa};
      sim_relax_report rr;
      rc = sim_statics_relax(m, d, &rc0, &rr, &err);
      assert_true(rr.iterations <= 3 * SIM_STATICS_POLL_ITER);
    } else {
      sim_statics_config sc = sim_default_statics_config();
      sc.relax.cancel = (sim_cancel){.stop = stop_after_n, .user = &sa};
      if (which == 2) sc.max_unknowns = 0; /* relaxation alone */
      sim_statics_report rep;
      rc = sim_statics_solve(m, d, &sc, &rep, &err);
    }
    double dt = now_s() - t0;
    print_message("      %s: SIM_CANCELLED after %d polls in %.3f s: %s\n",
                  which == 0   ? "relax"
                  : which == 1 ? "Newton"
                               : "relax-only solve",
                  sa.polls, dt, err.message);
    assert_int_equal(rc, SIM_CANCELLED);
    assert_int_equal(err.code, SIM_CANCELLED);
    assert_non_null(strstr(err.message, "cancelled"));
    assert_true(sa.polls >= 3 && sa.polls <= 4);
    assert_true(dt < 5.0);
    for (int i = 0; i < m->n_state; i++) /* wherever it stopped, the state is finite */
      assert_true(isfinite(d->y[i]));
  }
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_relax_converges_from_a_straight_start),
      cmocka_unit_test(test_statics_cancel_hook),
      cmocka_unit_test(test_relax_reports_no_equilibrium),
      cmocka_unit_test(test_newton_lar_matches_relaxation),
      cmocka_unit_test(test_statics_rigid_attitude_matches_dynamics),
      cmocka_unit_test(test_newton_from_rough_start),
      cmocka_unit_test(test_newton_reports_no_equilibrium),
      cmocka_unit_test(test_inverse_places_receiver),
      cmocka_unit_test(test_inverse_reports_unreachable),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
