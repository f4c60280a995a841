/* tests/test_system.c - the lumped-mass system against closed forms and balances. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "sim/system.h"
#include "tests/support.h"
#include "tests/models.h"

/* ---- Irvine's elastic catenary (closed form) ------------------------------------
 * Cable of unstretched length L0, weight w per unstretched length, stiffness EA,
 * from (0,0) to (l,h), z up. With H the horizontal tension and F(s) = F0 + w s the
 * vertical tension component at Lagrangian coordinate s:
 *   x(s) = H s/EA + (H/w) [asinh(F(s)/H) - asinh(F0/H)]
 *   z(s) = (F0 s + w s^2/2)/EA + (1/w) [sqrt(H^2+F(s)^2) - sqrt(H^2+F0^2)]
 *   T(s) = sqrt(H^2 + F(s)^2)                        (Irvine, Cable Structures, 1981) */
typedef struct catenary {
  double L0, w, EA, l, h, H, F0;
} catenary;

static void cat_xz(const catenary *c, double s, double *x, double *z) {
  double F = c->F0 + c->w * s;
  *x = c->H * s / c->EA + c->H / c->w * (asinh(F / c->H) - asinh(c->F0 / c->H));
  *z = (c->F0 * s + 0.5 * c->w * s * s) / c->EA +
       (sqrt(c->H * c->H + F * F) - sqrt(c->H * c->H + c->F0 * c->F0)) / c->w;
}

static double cat_tension(const catenary *c, double s) {
  double F = c->F0 + c->w * s;
  return sqrt(c->H * c->H + F * F);
}

/* Newton on (H, F0) so that the end lands at (l, h). */
static void cat_solve(catenary *c) {
  c->H = c->w * c->L0;
  c->F0 = -0.5 * c->w * c->L0;
  for (int it = 0; it < 100; it++) {
    double x, z;
    cat_xz(c, c->L0, &x, &z);
    double rx = x - c->l, rz = z - c->h;
    if (fabs(rx) + fabs(rz) < 1e-12 * c->L0) break;
    double e = 1e-7 * c->w * c->L0, x1, z1, x2, z2;
    c->H += e;
    cat_xz(c, c->L0, &x1, &z1);
    c->H -= e;
    c->F0 += e;
    cat_xz(c, c->L0, &x2, &z2);
    c->F0 -= e;
    double a = (x1 - x) / e, b = (x2 - x) / e, cc = (z1 - z) / e, dd = (z2 - z) / e;
    double det = a * dd - b * cc;
    double dh = (dd * rx - b * rz) / det, df = (-cc * rx + a * rz) / det, lam = 1.0;
    while (c->H - lam * dh <= 0.0)
      lam *= 0.5; /* keep H > 0 */
    c->H -= lam * dh;
    c->F0 -= lam * df;
  }
}

/* Relative errors of the lumped model with n elements against the catenary. */
static void catenary_errors(int n, double *e_sag, double *e_ta, double *e_tb) {
  sim_system_def def;
  tm_bench_line(&def, n, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  rc.tol_rel = 1e-9;
  assert_int_equal(sim_statics_relax(m, d, &rc, NULL, &err), 0);

  catenary c = {
      .L0 = 300.0, .w = 0.02375 * def.gravity_m_s2, .EA = 1.0575e6, .l = 200.0, .h = 200.0};
  cat_solve(&c);
  /* mid-length node: line node n/2 */
  const sim_element *mid = &m->elements[m->line_elem0[0] + n / 2];
  const double *p = d->pos + 3 * mid->a;
  double xe, ze;
  cat_xz(&c, 0.5 * c.L0, &xe, &ze);
  /* sag = distance from the chord (0,0)-(200,200) */
  double inv = 1.0 / sqrt(2.0);
  double sag_sim = fabs(p[0] * inv - p[2] * inv), sag_ex = fabs(xe * inv - ze * inv);
  *e_sag = fabs(sag_sim - sag_ex) / sag_ex;
  *e_ta = fabs(sim_line_end_tension(m, d, 0, 0) - cat_tension(&c, 0.0)) / cat_tension(&c, 0.0);
  *e_tb = fabs(sim_line_end_tension(m, d, 0, 1) - cat_tension(&c, c.L0)) / cat_tension(&c, c.L0);
  print_message("catenary n=%3d: sag %.4f m (exact %.4f m) err %.2e, T_a err %.2e, T_b err %.2e\n",
                n, sag_sim, sag_ex, *e_sag, *e_ta, *e_tb);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static void test_elastic_catenary(void **state) {
  (void)state;
  double s10, a10, b10, s20, a20, b20, s40, a40, b40;
  catenary_errors(10, &s10, &a10, &b10);
  catenary_errors(20, &s20, &a20, &b20);
  catenary_errors(40, &s40, &a40, &b40);
  const double tol = 0.01; /* issue: within 1% with 20 elements */
  assert_true(s20 < tol && a20 < tol && b20 < tol);
  /* and the error shrinks as elements are added */
  assert_true(s40 < s20 && s20 < s10);
  assert_true(fmax(a40, b40) < fmax(a20, b20) && fmax(a20, b20) < fmax(a10, b10));
}

/* Dynamic steady state equals statics (000 §III.A checked its dynamics the same way):
 * in a steady 5 m/s wind, displace the static shape, release, and let drag settle it. */
static void test_dynamic_settles_to_statics(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 10, 5.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *ds = sim_data_create(m), *dd = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  rc.tol_rel = 1e-10;
  assert_int_equal(sim_statics_relax(m, ds, &rc, NULL, &err), 0);
  /* start from the statics shape displaced 5 m sideways, release, and wait */
  for (int n = 0; n < m->n_free; n++)
    dd->y[3 * n + 1] = ds->y[3 * n + 1] + 5.0;
  for (int n = 0; n < m->n_free; n++) {
    dd->y[3 * n] = ds->y[3 * n];
    dd->y[3 * n + 2] = ds->y[3 * n + 2];
  }
  for (long k = 0; k < 300000; k++)
    sim_integrator_rk4.step(m, dd, 1e-3);
  sim_update_outputs(m, dd);
  double maxdiff = 0.0;
  for (int i = 0; i < 3 * m->n_free; i++)
    maxdiff = fmax(maxdiff, fabs(dd->y[i] - ds->y[i]));
  double ts = sim_line_end_tension(m, ds, 0, 0), td = sim_line_end_tension(m, dd, 0, 0);
  print_message("dynamic vs statics after 300 s: max node offset %.3e m, T_a %.6f vs %.6f N\n",
                maxdiff, td, ts);
  assert_true(maxdiff < 0.01); /* 1 cm on a 300 m line with about 40 m of sag */
  assert_rel(td, ts, 1e-3);    /* "within a fraction of a percent" (000): 0.1% */
  sim_data_free(ds);
  sim_data_free(dd);
  sim_model_free(m);
  tm_free(&def);
}

/* Energy drift over 100 s of an undamped, dragless, swinging line with RK4 at step dt. */
static double energy_drift(double dt, double *excess) {
  sim_system_def def;
  tm_bench_line(&def, 10, 0.0);
  def.lines[0].material.damping_ratio = 0.0;
  def.lines[0].material.cd_normal = 0.0;
  def.points[1].pos_m[0] = 250.0; /* a tauter line that stays taut while it swings */
  def.points[1].pos_m[2] = 150.0;
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  assert_int_equal(sim_statics_relax(m, d, &rc, NULL, &err), 0);
  double e_eq = sim_energy(m, d);
  for (int n = 0; n < m->n_free; n++) { /* kick the nodes sideways and upward */
    d->y[3 * m->n_free + 3 * n + 1] = 0.5;
    d->y[3 * m->n_free + 3 * n + 2] = 0.1;
  }
  sim_update_outputs(m, d);
  double e0 = sim_energy(m, d), worst = 0.0;
  long n = (long)llround(100.0 / dt), every = (long)llround(1.0 / dt);
  for (long k = 1; k <= n; k++) {
    sim_integrator_rk4.step(m, d, dt);
    if (k % every == 0) {
      sim_update_outputs(m, d);
      assert_int_equal(d->n_slack, 0);
      worst = fmax(worst, fabs(sim_energy(m, d) - e0));
    }
  }
  *excess = e0 - e_eq;
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
  return worst;
}

/* An undamped, dragless line conserves energy with RK4; what it loses is RK4's own
 * damping of the stiff axial modes, which vanishes as dt^4 or faster. */
static void test_energy_conservation(void **state) {
  (void)state;
  double ex, d1 = energy_drift(1e-3, &ex), d2 = energy_drift(5e-4, &ex);
  print_message("energy: oscillation energy %.4f J; worst drift over 100 s: %.3e J (%.2e) at "
                "1 ms, %.3e J (%.2e) at 0.5 ms, ratio %.1f\n",
                ex, d1, d1 / ex, d2, d2 / ex, d1 / d2);
  assert_true(d1 < 1e-3 * ex); /* stated bound: 0.1% of the oscillation energy at 1 ms */
  assert_true(d2 < d1 / 10.0); /* measured ratio 13.8 = 2^3.8 */
}

/* A slack element carries no compression, whatever its rate of change. */
static void test_slack_no_compression(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 4, 0.0);
  def.gravity_m_s2 = 0.0;
  def.lines[0].material.cd_normal = 0.0;
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0); /* 300 m over a 283 m chord: slack */
  sim_data *d = sim_data_create(m);
  /* nodes closing toward each other fast: damping alone would push */
  for (int n = 0; n < m->n_free; n++)
    d->y[3 * m->n_free + 3 * n] = (n % 2 ? 3.0 : -3.0);
  sim_update_outputs(m, d);
  for (int k = 0; k < m->n_elements; k++) {
    assert_true(d->elem_strain[k] < 0.0);
    assert_true(d->elem_tension[k] == 0.0);
  }
  for (int n = 0; n < m->n_nodes; n++)
    for (int j = 0; j < 3; j++)
      assert_true(d->force[3 * n + j] == 0.0);
  assert_int_equal(d->n_slack, m->n_elements);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* One element moving through still air: the drag is 000 eq 5, 1/2 rho C_d d l_u |v_p| v_p
 * normal to it and mu times that along it, split half to each end. */
static void test_element_drag_is_eq5(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 1, 0.0);
  def.gravity_m_s2 = 0.0;
  def.points[0].kind = def.points[1].kind = SIM_POINT_FREE;
  def.points[0].mass_kg = def.points[1].mass_kg = 1.0;
  def.points[1].pos_m[0] = 300.0; /* straight along X, unstretched */
  def.points[1].pos_m[2] = 0.0;
  def.lines[0].material.cd_tangential_ratio = 0.1;
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  const double v[3] = {2.0, 0.0, -3.0}; /* 2 m/s along, 3 m/s across (downward) */
  for (int n = 0; n < 2; n++)
    for (int j = 0; j < 3; j++)
      d->y[6 + 3 * n + j] = v[j];
  sim_update_outputs(m, d);
  double rho = d->rho[0], k = 0.5 * rho * 1.2 * 0.006 * 300.0;
  double fx = d->force[0] + d->force[3], fz = d->force[2] + d->force[5];
  assert_rel(fz, k * 3.0 * 3.0, 1e-12);         /* normal: opposes the downward motion */
  assert_rel(fx, -k * 0.1 * 2.0 * 2.0, 1e-12);  /* tangential: mu |v_q| v_q */
  assert_near(d->force[2], d->force[5], 1e-12); /* half to each end */
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* Seed 000's LAR system with the spherical aerostat in still air. */
static void test_lar_still_air_balance(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  assert_int_equal(m->n_state, 180); /* 000 §II.F: 186 less the aerostat's 3 rotations */
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  rc.tol_rel = 1e-10;
  sim_relax_report rr;
  assert_int_equal(sim_statics_relax(m, d, &rc, &rr, &err), 0);
  const int leash = 3, aero = 4, recv = 3;
  double g = def.gravity_m_s2;
  double net = def.points[aero].lift_N - def.points[aero].mass_kg * g; /* 34,895 N */
  double w_leash = def.lines[leash].length_m * def.lines[leash].material.mass_per_length_kg_m * g;
  double t_bottom = sim_line_end_tension(m, d, leash, 0);
  double t_top = sim_line_end_tension(m, d, leash, 1);
  print_message("LAR still air: relaxed in %ld iterations; leash bottom %.3f N (expect %.3f), "
                "top %.3f N (expect %.3f); receiver at z = %.3f m\n",
                rr.iterations, t_bottom, net - w_leash, t_top, net, sim_point_pos(m, d, recv)[2]);
  assert_rel(t_bottom, net - w_leash, 1e-3);
  assert_rel(t_top, net, 1e-3);
  /* the tethers balance the confluence point: forces of the three tethers, the leash,
   * the receiver's weight (its lumped element masses are inside the end forces) */
  double f[3] = {0, 0, -def.points[recv].mass_kg * g}, fl[3], scale = 0.0;
  for (int l = 0; l < 4; l++) {
    sim_line_end_force(m, d, l, l == leash ? 0 : 1, fl);
    for (int j = 0; j < 3; j++)
      f[j] += fl[j];
    scale = fmax(scale, sim_line_end_tension(m, d, l, l == leash ? 0 : 1));
  }
  double resid = sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]);
  print_message("confluence residual %.3e N against tensions of %.1f N\n", resid, scale);
  assert_true(resid < 1e-3 * scale);
  /* the symmetric system shares the load equally */
  double t1 = sim_line_end_tension(m, d, 0, 1);
  assert_rel(sim_line_end_tension(m, d, 1, 1), t1, 1e-3);
  assert_rel(sim_line_end_tension(m, d, 2, 1), t1, 1e-3);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static int all_finite(void *user, double t, const double *row, int n) {
  int *bad = user;
  if (!isfinite(t)) *bad = 1;
  for (int k = 0; k < n; k++)
    if (!isfinite(row[k])) *bad = 1;
  return 0;
}

/* An absurd step fails with the divergence error, never with NaNs in the output. */
static void test_absurd_step_diverges_cleanly(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 5.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_channels *ch = sim_channels_create(m);
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_config cfg = sim_default_run_config();
  cfg.dt_s = 0.25;
  cfg.output_dt_s = 0.25;
  cfg.duration_s = 500.0;
  cfg.guard_every = 0; /* the overflow path; with the guard (sim/stepguard.h) it fails at t = 0 */
  int bad = 0;
  sim_run_hooks hooks = {.user = &bad, .on_sample = all_finite};
  sim_run_report rep;
  memset(&err, 0, sizeof err);
  int rc = sim_run(m, d, ch, &cfg, &hooks, row, st, &rep, &err);
  print_message("diverged at t = %g s in %s: %s\n", err.t_s, err.where, err.message);
  assert_int_equal(rc, SIM_EDIVERGED);
  assert_int_equal(bad, 0);
  assert_true(err.t_s > 0.0 && err.t_s < 500.0);
  assert_non_null(strstr(err.message, "reduce dt_s below"));
  assert_true(err.where[0] != '\0');
  sim_data_reset(m, d);
  cfg.guard_every = 200;
  bad = 0;
  assert_int_equal(sim_run(m, d, ch, &cfg, &hooks, row, st, &rep, &err), SIM_EDIVERGED);
  assert_true(err.t_s == 0.0 && strstr(err.message, "largest stable dt") && bad == 0);
  free(row);
  free(st);
  sim_channels_free(ch);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* Invalid definitions are refused with a reason, not crashed on. */
static void test_model_rejects_bad_definitions(void **state) {
  (void)state;
  sim_system_def def;
  tm_bench_line(&def, 10, 0.0);
  sim_model *m = NULL;
  sim_error err;
  def.lines[0].point_b = 0;
  assert_int_equal(sim_model_create(&def, &m, &err), SIM_EINVAL);
  assert_null(m);
  def.lines[0].point_b = 1;
  def.lines[0].length_m = -1.0;
  assert_int_equal(sim_model_create(&def, &m, &err), SIM_EINVAL);
  def.lines[0].length_m = NAN;
  assert_int_equal(sim_model_create(&def, &m, &err), SIM_EINVAL);
  assert_non_null(strstr(err.where, "bench"));
  tm_free(&def);
}

/* Wind pushes the sphere and the line downwind. */
static void test_wind_drag_direction(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 8.0);
  def.wind.direction_rad = 0.5 * SIM_PI; /* toward +Y */
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  assert_int_equal(sim_statics_relax(m, d, &rc, NULL, &err), 0);
  const double *pa = sim_point_pos(m, d, 4), *pr = sim_point_pos(m, d, 3);
  print_message("wind toward +Y: aerostat at (%.2f, %.2f, %.2f), receiver (%.3f, %.3f, %.3f)\n",
                pa[0], pa[1], pa[2], pr[0], pr[1], pr[2]);
  assert_true(pa[1] > pr[1] + 1.0); /* the leash leans downwind */
  assert_true(pr[1] > 0.0);
  assert_near(pa[0], pr[0], 0.2); /* little cross-wind offset */
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_elastic_catenary),
      cmocka_unit_test(test_dynamic_settles_to_statics),
      cmocka_unit_test(test_energy_conservation),
      cmocka_unit_test(test_slack_no_compression),
      cmocka_unit_test(test_element_drag_is_eq5),
      cmocka_unit_test(test_lar_still_air_balance),
      cmocka_unit_test(test_absurd_step_diverges_cleanly),
      cmocka_unit_test(test_model_rejects_bad_definitions),
      cmocka_unit_test(test_wind_drag_direction),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
