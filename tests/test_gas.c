/* tests/test_gas.c - the lifting gas (sim/gas.h): the lift against the sizing module's
 * (sim/design.h) at the same conditions, constant lift below the pressure height and venting
 * above it, the superheat, a freed aerostat that levels off, the scenario keys. */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/runner.h"
#include "api/scenario.h"
#include "sim/consts.h"
#include "sim/design.h"
#include "sim/gas.h"
#include "sim/rigid.h"
#include "sim/run.h"
#include "tests/models.h"
#include "tests/support.h"

#define TOL_DESIGN_REL 1e-9 /* lift against sim_design at the same conditions (-) */

/* The tethered LAR body with a gas section (purity P, superheat s). */
typedef struct body {
  sim_system_def def;
  sim_point_def pts[2];
  sim_line_def line;
  sim_rigid_def rd;
} body;

static void make(body *b, double purity, double superheat) {
  tm_lar_tethered(&b->def, b->pts, &b->line, &b->rd, 0.0);
  b->pts[1].lift_N = 60000.0; /* the LAR's 79 kN is more than this ellipsoid can hold */
  b->def.atmosphere.site_altitude_m = 300.0;
  b->def.atmosphere.temperature_offset_K = 5.0;
  b->rd.gas = sim_default_gas_def();
  b->rd.gas.enabled = 1;
  b->rd.gas.purity = purity;
  b->rd.gas.superheat_K = superheat;
}

/* sim_design's gross lift (N) of hull h at altitude z (m ASL) with the ballonet fraction f. */
static double design_lift(const body *b, const sim_hull *h, double z, double f) {
  sim_design_def dd = sim_default_design_def();
  dd.atmosphere = b->def.atmosphere;
  dd.gravity_m_s2 = b->def.gravity_m_s2;
  dd.gas_purity = b->rd.gas.purity;
  dd.gas_superheat_K = b->rd.gas.superheat_K;
  dd.ballonet_fraction = f;
  sim_design_lift o;
  sim_design_payload(&dd, h, z - dd.atmosphere.site_altitude_m, &o);
  return o.gross_lift_kg * dd.gravity_m_s2;
}

static void test_lift_against_sizing(void **state) {
  (void)state;
  const double sh[2] = {0.0, 12.0}, pur[2] = {1.0, 0.95};
  for (int c = 0; c < 2; c++) {
    body b;
    make(&b, pur[c], sh[c]);
    sim_model *m;
    sim_data *d;
    support_build(&b.def, &m, &d);
    const sim_rigid *r = &m->rigids[0];
    assert_int_equal(r->gas_on, 1);
    double worst = 0.0, lift0 = 0.0;
    for (int k = 0; k <= 8; k++) { /* from the start up to past the pressure height */
      const double z = 200.0 + 500.0 * k, zasl = z + 300.0;
      double rho = sim_atmosphere_density(&b.def.atmosphere, zasl), fill, rg, s;
      double lift = sim_gas_lift(m, r, d->gas_mass[0], rho, zasl, 0.0, &fill, &rg, &s);
      double ref = design_lift(&b, &r->hull, zasl, fill);
      worst = fmax(worst, fabs(lift / ref - 1.0));
      if (k == 0) lift0 = lift;
      print_message("purity %.2f superheat %4.1f K, z %5.0f m ASL: lift %.2f N (sizing at the "
                    "same fill %.4f: %.2f N)%s\n",
                    pur[c], s, zasl, lift, fill, ref, zasl > r->gas_pressure_height ? " full" : "");
      /* without superheat the lift is constant below the pressure height (a superheat of so
         many K is a temperature ratio that changes with height) */
      if (zasl < r->gas_pressure_height && sh[c] == 0.0) assert_rel(lift, lift0, 1e-9);
    }
    print_message("  pressure height %.1f m ASL; largest difference from the sizing %.3g\n",
                  r->gas_pressure_height, worst);
    assert_true(worst <= TOL_DESIGN_REL);
    assert_rel(lift0, b.pts[1].lift_N, 1e-12); /* the gas makes lift_N at the start */
    support_release(m, d);
  }
  /* a warmer gas lifts more (the ballonet gives the gas room) */
  body b0, b1;
  make(&b0, 1.0, 0.0);
  make(&b1, 1.0, 0.0);
  b1.rd.gas.n_series = 2;
  b1.rd.gas.series_t_s[0] = 0.0;
  b1.rd.gas.series_K[0] = 0.0;
  b1.rd.gas.series_t_s[1] = 100.0;
  b1.rd.gas.series_K[1] = 10.0;
  sim_model *m;
  sim_data *d;
  support_build(&b1.def, &m, &d);
  double rho, f0, f1;
  sim_model_air(m, 200.0, &rho, NULL, NULL);
  double l0 = sim_gas_lift(m, &m->rigids[0], d->gas_mass[0], rho, 500.0, 0.0, &f0, NULL, NULL);
  double l1 = sim_gas_lift(m, &m->rigids[0], d->gas_mass[0], rho, 500.0, 100.0, &f1, NULL, NULL);
  print_message("superheat 0 -> 10 K: lift %.1f -> %.1f N, ballonet fill %.4f -> %.4f\n", l0, l1,
                f0, f1);
  assert_true(l1 > l0 && f1 < f0);
  support_release(m, d);
}

/* The body freed at the start (no tether): it climbs, the gas vents above the pressure height,
 * it levels off where lift equals weight. */
static void test_free_climb_vents(void **state) {
  (void)state;
  body b;
  make(&b, 1.0, 0.0);
  b.def.n_lines = 0;
  b.pts[1].lift_N = 1.05 * 4539.0 * 9.80665 + 0.0; /* 5% free lift */
  b.rd.aerodynamics = 1;
  b.rd.cg_m[0] = 0.0; /* free: G under B, O at B (no tether pulls) */
  b.rd.cg_m[2] = -3.0;
  b.rd.attach_m[0] = b.rd.attach_m[2] = 0.0;
  b.rd.euler0_rad[1] = 0.0;
  sim_model *m;
  sim_data *d;
  b.def.points = &b.pts[1];
  b.def.n_points = 1;
  b.def.ceiling_m = 8000.0;
  support_build(&b.def, &m, &d);
  const sim_rigid *r = &m->rigids[0];
  sim_update_outputs(m, d);
  {
    double rho0, f0;
    sim_model_air(m, 200.0, &rho0, NULL, NULL);
    const double l0 = sim_gas_lift(m, r, d->gas_mass[0], rho0, 500.0, 0.0, &f0, NULL, NULL);
    print_message("start: lift %.1f N (lift_N %.1f), weight %.1f N, ballonet fill %.4f\n", l0,
                  b.pts[1].lift_N, 4539.0 * 9.80665, f0);
  }
  sim_channels *ch = sim_channels_create(m);
  int kl = -1, kf = -1;
  for (int k = 0; k < ch->n; k++) {
    if (strcmp(ch->ch[k].name, "aerostat.lift") == 0) kl = k;
    if (strcmp(ch->ch[k].name, "aerostat.ballonet_fill") == 0) kf = k;
  }
  assert_true(kl >= 0 && kf >= 0);
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = 1500.0;
  cfg.dt_s = 0.01;
  cfg.output_dt_s = 1.0;
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_report rep;
  sim_error err;
  int rc = sim_run(m, d, ch, &cfg, NULL, row, st, &rep, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  const double z = d->y[3 * r->node + 2] + 300.0, w = 4539.0 * 9.80665;
  print_message("freed body (5%% free lift): z %.0f m ASL after 1500 s (pressure height %.0f m), "
                "lift %.1f N vs weight %.1f N, gas %.2f of its start, fill %.4f\n",
                z, r->gas_pressure_height, row[kl], w, d->gas_mass[0] / r->gas_mass0, row[kf]);
  assert_true(z > r->gas_pressure_height);
  assert_true(d->gas_mass[0] < r->gas_mass0);
  assert_rel(row[kl], w, 0.01);
  assert_true(row[kf] < 0.01); /* the hull (nearly) full: it floats at its venting height */
  free(row);
  free(st);
  sim_channels_free(ch);
  support_release(m, d);
}

static void test_scenario_keys(void **state) {
  (void)state;
  static const struct {
    const char *gas, *pointer, *fragment;
  } bad[] = {
      {"{\"purity\": 0}", "/points/1/body/gas/purity", "> 0"},
      {"{\"superheat_series\": [[0, 1], [0, 2]]}", "/points/1/body/gas/superheat_series/1",
       "increase"},
      {"{\"superheat_series\": [[0]]}", "/points/1/body/gas/superheat_series/0", "[t_s, K]"},
      {"{\"heat\": 1}", "/points/1/body/gas/heat", "unknown key"},
  };
  for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
    support_expect_body_error("api/examples/tcom365-ballonet.json", 1, "gas", bad[i].gas,
                              bad[i].pointer, bad[i].fragment);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_lift_against_sizing),
      cmocka_unit_test(test_free_climb_vents),
      cmocka_unit_test(test_scenario_keys),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
