/* tests/test_control.c - winches, PID receiver control, slews, and dynamics vs statics
 * for the spherical LAR (seed 000 §III). Runs use dt = 2 ms (the LAR's RK4 stable step
 * is 2.8 ms) to keep the file under a few seconds. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sim/consts.h"
#include "sim/control.h"
#include "sim/integrate.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "tests/models.h"
#include "tests/support.h"

#define DT 0.002

/* ---- a LAR run with the controller, recording the control channels ---- */

typedef struct rec {
  int n, cap, nch;
  double *t;   /* cap */
  double *row; /* cap x nch */
  int i_err, i_len0;
} rec;

static int on_sample(void *user, double t, const double *row, int n) {
  rec *r = user;
  if (r->n >= r->cap) return 0;
  r->t[r->n] = t;
  memcpy(r->row + (size_t)r->n * r->nch, row, sizeof(double) * (size_t)n);
  r->n++;
  return 0;
}

typedef struct lar_run {
  rec r;
  sim_control_metrics metrics;
  double lengths_final[3];
  double err_final;
} lar_run;

static sim_control_def lar_control(int enabled, double za_deg) {
  sim_control_def cd = sim_default_control_def();
  cd.n_winches = 3;
  for (int j = 0; j < 3; j++)
    cd.winches[j].line = j;
  cd.point = 3;
  cd.enabled = enabled;
  cd.has_target = 1;
  cd.target.spherical = 1;
  cd.target.zenith_rad = za_deg * SIM_DEG;
  cd.target.radius_m = 500.0;
  return cd;
}

/* The model's channels plus the controller's (sim_control_channel_*). */
static sim_channels *control_channels(const sim_model *m, const sim_control *c) {
  int ne = sim_control_channel_count(c);
  const char *names[64], *units[64];
  assert_true(ne <= 64);
  for (int i = 0; i < ne; i++) {
    names[i] = sim_control_channel_name(c, i);
    units[i] = sim_control_channel_unit(c, i);
  }
  return sim_channels_create_extra(m, ne, names, units);
}

/* Runs the LAR of def with control cd for duration_s; samples every out_dt. */
static void run_lar(const sim_system_def *def, const sim_control_def *cd, double duration_s,
                    double out_dt, lar_run *out) {
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(def, &m, &err), 0);
  sim_control *c = NULL;
  int rc = sim_control_create(m, cd, &c, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  sim_data *d = sim_data_create(m);
  sim_control_start(c, m, d, 1);
  sim_channels *ch = control_channels(m, c);
  memset(out, 0, sizeof *out);
  out->r.cap = (int)(duration_s / out_dt) + 4;
  out->r.nch = ch->n;
  out->r.t = calloc((size_t)out->r.cap, sizeof(double));
  out->r.row = calloc((size_t)out->r.cap * (size_t)ch->n, sizeof(double));
  for (int k = 0; k < ch->n; k++) {
    if (strcmp(ch->ch[k].name, "control.error") == 0) out->r.i_err = k;
    if (strcmp(ch->ch[k].name, "tether1.length") == 0) out->r.i_len0 = k;
  }
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = duration_s;
  cfg.dt_s = DT;
  cfg.output_dt_s = out_dt;
  sim_run_hooks hooks = {.user = &out->r,
                         .on_sample = on_sample,
                         .actuator = c,
                         .before_step = sim_control_hook_step,
                         .before_sample = sim_control_hook_sample,
                         .after_step = sim_control_hook_after_step};
  sim_run_report rep;
  rc = sim_run(m, d, ch, &cfg, &hooks, row, st, &rep, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  out->metrics = *sim_control_get_metrics(c);
  for (int j = 0; j < 3; j++)
    out->lengths_final[j] = d->line_length[j];
  out->err_final = out->r.row[(size_t)(out->r.n - 1) * out->r.nch + out->r.i_err];
  free(row);
  free(st);
  sim_channels_free(ch);
  sim_data_free(d);
  sim_control_free(c);
  sim_model_free(m);
}

static void lar_free(lar_run *r) {
  free(r->r.t);
  free(r->r.row);
}

/* max and standard deviation of the error over t >= t0 */
static void err_stats(const lar_run *r, double t0, double *emax, double *estd) {
  double mx = 0.0, s = 0.0, s2 = 0.0;
  int n = 0;
  for (int i = 0; i < r->r.n; i++) {
    if (r->r.t[i] < t0) continue;
    double e = r->r.row[(size_t)i * r->r.nch + r->r.i_err];
    mx = fmax(mx, e);
    s += e;
    s2 += e * e;
    n++;
  }
  *emax = mx;
  *estd = n ? sqrt(fmax(0.0, s2 / n - (s / n) * (s / n))) : 0.0;
}

/* ---- tests ---- */

/* Winding a line in and out keeps mass, weight and inverse mass consistent. */
static void test_line_length_keeps_masses_consistent(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  double mu = def.lines[0].material.mass_per_length_kg_m, total0 = 0.0, total1 = 0.0;
  for (int n = 0; n < m->n_nodes; n++)
    total0 += d->node_mass[n];
  assert_int_equal(sim_data_set_line_length(m, d, 0, 1000.0), 0);
  for (int n = 0; n < m->n_nodes; n++)
    total1 += d->node_mass[n];
  assert_near(total1 - total0, mu * (1000.0 - 1296.0), 1e-9);
  const sim_element *el = &d->elements[m->line_elem0[0] + 4];
  assert_near(el->lu, 100.0, 1e-12);
  assert_near(el->mass, mu * 100.0, 1e-12);
  int n = el->b; /* an interior node: mass = one element's */
  assert_near(d->node_mass[n], mu * 100.0, 1e-9);
  assert_near(1.0 / d->inv_mass[n], mu * 100.0, 1e-9);
  assert_near(d->f_const[3 * n + 2], -mu * 100.0 * def.gravity_m_s2, 1e-9);
  assert_int_equal(sim_data_set_line_length(m, d, 0, 1296.0), 0);
  for (int k = 0; k < m->n_nodes; k++) {
    assert_near(d->node_mass[k], m->node_mass[k], 1e-9);
    assert_near(d->f_const[3 * k + 2], m->f_const[3 * k + 2], 1e-8);
  }
  assert_true(sim_data_set_line_length(m, d, 0, -1.0) == SIM_EINVAL);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

/* 000 §III.A: the dynamics settle to the statics. Start at the still-air equilibrium, blow
 * 8 m/s for 400 s (aerodynamic and 0.017 structural damping), compare with Newton statics
 * in that wind: positions within 5 cm, line end tensions within 0.5%. */
static void test_dynamics_settle_to_statics(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 8.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *ds = sim_data_create(m), *dd = sim_data_create(m);
  assert_int_equal(sim_statics_solve(m, ds, NULL, NULL, &err), 0);
  /* the dynamic run starts from the equilibrium in still air */
  sim_system_def def0;
  tm_lar_spherical(&def0, 0.0);
  sim_model *m0 = NULL;
  assert_int_equal(sim_model_create(&def0, &m0, &err), 0);
  sim_data *d0 = sim_data_create(m0);
  assert_int_equal(sim_statics_solve(m0, d0, NULL, NULL, &err), 0);
  memcpy(dd->y, d0->y, sizeof(double) * (size_t)m->n_state);
  sim_channels *ch = sim_channels_create(m);
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = 400.0;
  cfg.dt_s = DT;
  cfg.output_dt_s = 10.0;
  sim_run_report rep;
  assert_int_equal(sim_run(m, dd, ch, &cfg, NULL, row, st, &rep, &err), 0);
  sim_update_outputs(m, dd);
  double dx = 0.0, dT = 0.0;
  for (int i = 0; i < 3 * m->n_free; i++)
    dx = fmax(dx, fabs(dd->y[i] - ds->y[i]));
  for (int l = 0; l < m->n_lines; l++)
    for (int e = 0; e < 2; e++) {
      double a = sim_line_end_tension(m, dd, l, e), b = sim_line_end_tension(m, ds, l, e);
      dT = fmax(dT, fabs(a - b) / b);
    }
  const double *pr = sim_point_pos(m, ds, 3);
  print_message("8 m/s: receiver at (%.3f, %.3f, %.3f) m; dynamics - statics: positions %.2e m, "
                "tensions %.2e relative\n",
                pr[0], pr[1], pr[2], dx, dT);
  assert_true(dx < 0.05);  /* named tolerance: 5 cm */
  assert_true(dT < 0.005); /* named tolerance: 0.5% (000 §III.A: "a fraction of a percent") */
  free(row);
  free(st);
  sim_channels_free(ch);
  sim_data_free(ds);
  sim_data_free(dd);
  sim_data_free(d0);
  sim_model_free(m);
  sim_model_free(m0);
  tm_free(&def);
  tm_free(&def0);
}

/* A constant-wind step (calm, then 6 m/s following the power-law profile from t = 10 s):
 * with the PID (5, 3 s, 1/s) the error falls back below 2 cm within 60 s of the step; with
 * the controller off the receiver stays displaced. */
static void test_step_disturbance_rejected(void **state) {
  (void)state;
  sim_gust_event_def g = sim_default_gust_event_def();
  g.kind = SIM_GUST_STEP;
  g.t_start_s = 10.0;
  g.speed_m_s = 6.0;
  g.convection_m_s = 0.0;
  g.follow_profile = 1;
  double e_end[2], e_peak[2];
  for (int on = 0; on < 2; on++) {
    sim_system_def def;
    tm_lar_spherical(&def, 0.0);
    def.wind.n_gusts = 1;
    def.wind.gusts = &g;
    sim_control_def cd = lar_control(on, 0.0);
    lar_run r;
    run_lar(&def, &cd, 100.0, 0.1, &r);
    double emax, estd;
    err_stats(&r, 70.0, &emax, &estd);
    e_end[on] = emax;
    e_peak[on] = r.metrics.e_max_m;
    print_message("step 6 m/s, control %s: E_max %.3f m (in plane %.3f, out %.3f), max error "
                  "over 60-90 s after the step %.4f m, P_max %.2f kW\n",
                  on ? "on " : "off", r.metrics.e_max_m, r.metrics.e_in_plane_max_m,
                  r.metrics.e_out_plane_max_m, emax, 1e-3 * r.metrics.p_max_W);
    lar_free(&r);
    tm_free(&def);
  }
  assert_true(e_end[1] < 0.02);            /* rejected: below 2 cm 60 s after the step */
  assert_true(e_end[0] > 0.5 * e_peak[0]); /* off: the offset persists */
  assert_true(e_end[0] > 5.0 * e_end[1]);
}

/* 000 §III.D, Fig. 8: zenith -60 to +60 deg in 500 s at azimuth 0 in a 10 m/s wind toward
 * +X (with von Karman turbulence, seed 1), open loop (eq 23 on the lengths, controller off)
 * and closed loop (eq 23 on the zenith, PID on). Both end near the target; the closed loop
 * ends with the smaller terminal oscillation. */
static void test_slew_open_and_closed_loop(void **state) {
  (void)state;
  double term_max[2], term_std[2];
  for (int closed = 0; closed < 2; closed++) {
    sim_system_def def;
    tm_lar_spherical(&def, 10.0);
    def.wind.turbulence = sim_default_turbulence_def();
    def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    def.seed = 1;
    sim_control_def cd = lar_control(1, -60.0);
    cd.n_moves = 1;
    cd.moves[0].start_s = 10.0;
    cd.moves[0].duration_s = 500.0;
    cd.moves[0].kind = closed ? SIM_MOVE_CLOSED_LOOP : SIM_MOVE_OPEN_LOOP;
    cd.moves[0].target = cd.target;
    cd.moves[0].target.zenith_rad = 60.0 * SIM_DEG;
    lar_run r;
    run_lar(&def, &cd, 610.0, 0.5, &r);
    err_stats(&r, 540.0, &term_max[closed], &term_std[closed]);
    print_message("slew %s: final lengths %.2f %.2f %.2f m, terminal error (last 70 s) max "
                  "%.2e m, std %.2e m, P_max %.1f kW\n",
                  closed ? "closed loop" : "open loop  ", r.lengths_final[0], r.lengths_final[1],
                  r.lengths_final[2], term_max[closed], term_std[closed], 1e-3 * r.metrics.p_max_W);
    lar_free(&r);
    tm_free(&def);
  }
  assert_true(term_max[0] < 1.0);         /* open loop: within 1 m of the target at the end */
  assert_true(term_max[1] < 0.15);        /* closed loop: within 15 cm */
  assert_true(term_std[1] < term_std[0]); /* 000: smaller terminal oscillation closed loop */
}

/* 000 Table 1's trend for the spherical LAR: zenith 0, azimuth 0, wind toward +X, gains
 * 5/3/1, von Karman turbulence (000 eq 14-17): E_max and P_max grow with the wind. */
static void test_emax_pmax_grow_with_wind(void **state) {
  (void)state;
  const double speeds[] = {2.0, 4.0, 6.0, 8.0, 10.0};
  double e_prev = 0.0, p_prev = 0.0;
  for (int i = 0; i < 5; i++) {
    sim_system_def def;
    tm_lar_spherical(&def, speeds[i]);
    def.wind.turbulence = sim_default_turbulence_def();
    def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    def.seed = 1;
    sim_control_def cd = lar_control(1, 0.0);
    lar_run r;
    run_lar(&def, &cd, 200.0, 0.5, &r);
    print_message("U_g %4.1f m/s: E_max %5.1f cm (in plane %4.1f, out %5.1f), P_max %6.2f kW\n",
                  speeds[i], 100.0 * r.metrics.e_max_m, 100.0 * r.metrics.e_in_plane_max_m,
                  100.0 * r.metrics.e_out_plane_max_m, 1e-3 * r.metrics.p_max_W);
    assert_true(r.metrics.e_max_m > e_prev);
    assert_true(r.metrics.p_max_W > p_prev);
    assert_true(r.metrics.p_max_W < 50e3); /* within 000's 50 kW budget */
    e_prev = r.metrics.e_max_m;
    p_prev = r.metrics.p_max_W;
    lar_free(&r);
    tm_free(&def);
  }
}

/* Issue 16: P_max of a LAR turbulent run is not the start transient. Old behaviour (no
 * ramp, metrics from t = 0) is measured and printed for comparison; with the defaults
 * (turbulence ramp-in 5 s, metrics from its end) P_max falls after the first second. */
static void test_pmax_not_in_start_transient(void **state) {
  (void)state;
  for (int variant = 0; variant < 3; variant++) {
    sim_system_def def;
    tm_lar_spherical(&def, 10.0);
    def.wind.turbulence = sim_default_turbulence_def();
    def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    if (variant == 0) def.wind.turbulence.ramp_s = 0.0; /* turbulence at once */
    def.seed = 2;
    sim_control_def cd = lar_control(1, 60.0);
    if (variant < 2) cd.metrics_start_s = 0.0; /* 0, 1: window from t = 0 */
    lar_run r;
    run_lar(&def, &cd, 40.0, 0.5, &r);
    print_message("%s: P_max %.2f kW at t = %.3f s, E_max %.1f cm at t = %.2f s (window from "
                  "%.1f s)\n",
                  variant == 0   ? "no ramp, window 0  "
                  : variant == 1 ? "5 s ramp, window 0 "
                                 : "defaults           ",
                  1e-3 * r.metrics.p_max_W, r.metrics.t_p_max_s, 100.0 * r.metrics.e_max_m,
                  r.metrics.t_e_max_s, r.metrics.start_s);
    if (variant == 2) {
      assert_near(r.metrics.start_s, 5.0, 0.0); /* the default window: after the ramp */
      assert_true(r.metrics.t_p_max_s >= 1.0);
      assert_true(r.metrics.t_p_max_s >= r.metrics.start_s);
      assert_true(r.metrics.p_max_W > 0.0);
    }
    if (variant == 1) assert_true(r.metrics.t_p_max_s >= 1.0); /* the ramp alone suffices */
    lar_free(&r);
    tm_free(&def);
  }
}

/* Issue 16, 000 §III.B: the second gain set (5.3, 3, 3) applies for theta_az + 120 <
 * theta_w < theta_az + 240 deg, the base set (5, 3, 1) elsewhere; the sectors switch at
 * their stated bounds, wrap through 0, and a run uses the set its geometry selects. */
static void test_gain_schedule_sectors(void **state) {
  (void)state;
  sim_control_def cd = lar_control(1, 60.0);
  cd.n_gain_sets = 1;
  cd.gain_sets[0] = (sim_gain_set){.from_rad = 120.0 * SIM_DEG,
                                   .to_rad = 240.0 * SIM_DEG,
                                   .kp = 5.3,
                                   .kd_s = 3.0,
                                   .ki_1_s = 3.0};
  const double az[4] = {0.0, 45.0, 105.0, 300.0};
  for (int i = 0; i < 4; i++) {
    double a = az[i] * SIM_DEG;
    assert_int_equal(sim_control_gain_set_at(&cd, a + 119.99 * SIM_DEG, a), -1);
    assert_int_equal(sim_control_gain_set_at(&cd, a + 120.01 * SIM_DEG, a), 0);
    assert_int_equal(sim_control_gain_set_at(&cd, a + 180.0 * SIM_DEG, a), 0);
    assert_int_equal(sim_control_gain_set_at(&cd, a + 239.99 * SIM_DEG, a), 0);
    assert_int_equal(sim_control_gain_set_at(&cd, a + 240.01 * SIM_DEG, a), -1);
    assert_int_equal(sim_control_gain_set_at(&cd, a - 360.0 * SIM_DEG + 200 * SIM_DEG, a), 0);
    assert_int_equal(sim_control_gain_set_at(&cd, a, a), -1);
  }
  /* a sector through 0: [300, 60) deg */
  sim_control_def cw = cd;
  cw.gain_sets[0].from_rad = 300.0 * SIM_DEG;
  cw.gain_sets[0].to_rad = 60.0 * SIM_DEG;
  assert_int_equal(sim_control_gain_set_at(&cw, 0.0, 0.0), 0);
  assert_int_equal(sim_control_gain_set_at(&cw, 59.9 * SIM_DEG, 0.0), 0);
  assert_int_equal(sim_control_gain_set_at(&cw, 60.1 * SIM_DEG, 0.0), -1);
  assert_int_equal(sim_control_gain_set_at(&cw, 299.9 * SIM_DEG, 0.0), -1);
  assert_int_equal(sim_control_gain_set_at(&cw, 300.1 * SIM_DEG, 0.0), 0);
  /* in a run: wind toward 180 deg, target at azimuth 0 -> the second set, every update;
   * wind toward 0 deg -> the base set; the second set moves the winches differently */
  double pmax[2];
  for (int k = 0; k < 2; k++) {
    sim_system_def def;
    tm_lar_spherical(&def, 6.0);
    def.wind.direction_rad = k ? SIM_PI : 0.0;
    def.wind.turbulence = sim_default_turbulence_def();
    def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    def.seed = 3;
    lar_run r;
    run_lar(&def, &cd, 12.0, 0.5, &r);
    assert_int_equal(r.metrics.gain_set, k ? 0 : -1);
    assert_int_equal(r.metrics.gain_set_updates, k ? r.metrics.updates : 0);
    pmax[k] = r.metrics.p_max_W;
    lar_free(&r);
    tm_free(&def);
  }
  assert_true(pmax[0] > 0.0 && pmax[1] > 0.0);
  /* bad sets are refused */
  sim_system_def def;
  tm_lar_spherical(&def, 6.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_control *c = NULL;
  sim_control_def bad = cd;
  bad.gain_sets[0].kp = -1.0;
  assert_int_equal(sim_control_create(m, &bad, &c, &err), SIM_EINVAL);
  bad = cd;
  bad.n_gain_sets = SIM_CONTROL_MAX_GAIN_SETS + 1;
  assert_int_equal(sim_control_create(m, &bad, &c, &err), SIM_EINVAL);
  sim_model_free(m);
  tm_free(&def);
}

/* The derivative on the measurement equals the literal eq 20 on a fixed target (the
 * target's rate is 0), bit for bit. */
static void test_derivative_modes_agree_on_fixed_target(void **state) {
  (void)state;
  double len[2][3];
  for (int k = 0; k < 2; k++) {
    sim_system_def def;
    tm_lar_spherical(&def, 8.0);
    def.wind.turbulence = sim_default_turbulence_def();
    def.wind.turbulence.model = SIM_TURB_VON_KARMAN;
    def.seed = 4;
    sim_control_def cd = lar_control(1, 30.0);
    cd.derivative = k ? SIM_DERIV_ERROR : SIM_DERIV_MEASUREMENT;
    lar_run r;
    run_lar(&def, &cd, 8.0, 0.5, &r);
    memcpy(len[k], r.lengths_final, sizeof len[k]);
    lar_free(&r);
    tm_free(&def);
  }
  assert_memory_equal(len[0], len[1], sizeof len[0]);
}

/* The speed and power limits hold. */
static void test_winch_limits(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 10.0);
  sim_control_def cd = lar_control(1, -20.0);
  cd.n_moves = 1;
  cd.moves[0].start_s = 1.0;
  cd.moves[0].duration_s = 40.0;
  cd.moves[0].kind = SIM_MOVE_CLOSED_LOOP;
  cd.moves[0].target = cd.target;
  cd.moves[0].target.zenith_rad = 0.0;
  for (int j = 0; j < 3; j++) {
    cd.winches[j].max_speed_m_s = 2.0;
    cd.winches[j].max_power_W = 20e3;
  }
  lar_run r;
  run_lar(&def, &cd, 60.0, 0.1, &r);
  long sat = 0;
  for (int j = 0; j < 3; j++) {
    assert_true(r.metrics.speed_max_m_s[j] <= 2.0 + 1e-12);
    assert_true(r.metrics.p_max_winch_W[j] <= 20e3 * (1.0 + 1e-12));
    sat += r.metrics.saturated_updates[j];
  }
  print_message("limited slew: P_max %.2f kW, %ld saturated control updates\n",
                1e-3 * r.metrics.p_max_W, sat);
  assert_true(sat > 0);
  lar_free(&r);
  tm_free(&def);
}

/* The winch's ramp (sim/control.h): over a step the line holds the ramp's mean and gets L(t + dt)
 * after it; a control period that is not a whole number of steps (10 ms at 4 ms steps) moves the
 * winch by exactly v T_c, not by v x 3 steps. With dt_s "auto" the step divides the period. */
static void test_winch_ramp_held_at_its_mean(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_control_def cd = lar_control(1, 0.0);
  cd.control_dt_s = 0.01;
  sim_control *c = NULL;
  assert_int_equal(sim_control_create(m, &cd, &c, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_control_start(c, m, d, 1);
  const int rn = m->point_node[cd.point];
  assert_true(rn < m->n_free);
  d->y[3 * rn + 0] += 0.01; /* off the target: the PID moves the winches */
  d->y[3 * rn + 2] -= 0.006;
  const double dt = 0.004, tc = 0.01;
  double L0[3], v[3], out[64];
  for (int j = 0; j < 3; j++)
    L0[j] = d->line_length[j];
  /* three steps of one period: runs 4, 4 and 2 ms of the 4 ms step */
  const double run[3] = {dt, dt, tc - 2 * dt};
  double moved = 0.0;
  for (int k = 0; k < 3; k++) {
    d->t = k * dt;
    assert_int_equal(sim_control_step(m, c, d, dt, &err), 0);
    if (k == 0) {
      sim_control_channel_values(m, c, d, out);
      for (int j = 0; j < 3; j++)
        v[j] = out[4 * j + 1]; /* per winch: length, speed, power, error */
      print_message("winch speeds %.4g %.4g %.4g m/s\n", v[0], v[1], v[2]);
      assert_true(fabs(v[0]) > 1e-3);
    }
    const double a = run[k];
    for (int j = 0; j < 3; j++) {
      const double mean = L0[j] + v[j] * (moved + a - 0.5 * a * a / dt);
      assert_true(fabs(d->line_length[j] - mean) <= 1e-12 * L0[j]);
    }
    moved += a;
    d->t = (k + 1) * dt;
    assert_int_equal(sim_control_after_step(m, c, d), 0);
    for (int j = 0; j < 3; j++) {
      assert_true(fabs(d->line_length[j] - (L0[j] + v[j] * moved)) <= 1e-12 * L0[j]);
      assert_true(sim_control_winch_length(c, j) == d->line_length[j]);
    }
  }
  for (int j = 0; j < 3; j++) /* exactly v T_c over the period */
    assert_true(fabs(d->line_length[j] - (L0[j] + v[j] * tc)) <= 1e-12 * L0[j]);
  /* a caller that never calls sim_control_after_step gets the same means over the steps */
  d->t = 0.0;
  sim_control_start(c, m, d, 1);
  d->y[3 * rn + 0] += 0.01;
  d->y[3 * rn + 2] -= 0.006;
  moved = 0.0;
  for (int k = 0; k < 3; k++) {
    d->t = k * dt;
    assert_int_equal(sim_control_step(m, c, d, dt, &err), 0);
    const double a = run[k];
    for (int j = 0; j < 3; j++)
      assert_true(fabs(d->line_length[j] - (L0[j] + v[j] * (moved + a - 0.5 * a * a / dt))) <=
                  1e-12 * L0[j]);
    moved += a;
  }
  sim_data_free(d);

  /* dt_s "auto" divides the control period: one update per period */
  d = sim_data_create(m);
  sim_control_start(c, m, d, 1);
  sim_channels *ch = control_channels(m, c);
  double *row = calloc((size_t)ch->n, sizeof(double));
  sim_stats *st = calloc((size_t)ch->n, sizeof(sim_stats));
  sim_run_config cfg = sim_default_run_config();
  cfg.duration_s = 1.0;
  cfg.dt_auto = 1;
  cfg.period_s = tc;
  cfg.output_dt_s = 0.1;
  sim_run_hooks hooks = {.actuator = c,
                         .before_step = sim_control_hook_step,
                         .before_sample = sim_control_hook_sample,
                         .after_step = sim_control_hook_after_step};
  sim_run_report rep;
  assert_int_equal(sim_run(m, d, ch, &cfg, &hooks, row, st, &rep, &err), 0);
  const double n = tc / rep.dt_s;
  print_message("dt auto %.6g s: %.6g steps per control period, %ld updates in 1 s\n", rep.dt_s, n,
                sim_control_get_metrics(c)->updates);
  assert_true(fabs(n - round(n)) < 1e-9 && n >= 1.0);
  assert_int_equal(sim_control_get_metrics(c)->updates, 100);
  free(row);
  free(st);
  sim_channels_free(ch);
  sim_data_free(d);
  sim_control_free(c);
  sim_model_free(m);
  tm_free(&def);
}

static void test_bad_definitions(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_spherical(&def, 0.0);
  sim_model *m = NULL;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_control *c = NULL;
  sim_control_def cd = lar_control(1, 0.0);
  cd.winches[0].line = 3; /* the leash: its first end is the receiver, not a fixed point */
  assert_true(sim_control_create(m, &cd, &c, &err) == SIM_EINVAL);
  print_message("%s: %s\n", err.where, err.message);
  cd = lar_control(1, 0.0);
  cd.has_target = 0;
  assert_true(sim_control_create(m, &cd, &c, &err) == SIM_EINVAL);
  cd = lar_control(1, 0.0);
  cd.n_moves = 2;
  cd.moves[0].start_s = 0.0;
  cd.moves[0].duration_s = 100.0;
  cd.moves[1].start_s = 50.0; /* overlaps */
  cd.moves[1].duration_s = 10.0;
  assert_true(sim_control_create(m, &cd, &c, &err) == SIM_EINVAL);
  assert_null(c);
  sim_model_free(m);
  tm_free(&def);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_line_length_keeps_masses_consistent),
      cmocka_unit_test(test_bad_definitions),
      cmocka_unit_test(test_dynamics_settle_to_statics),
      cmocka_unit_test(test_step_disturbance_rejected),
      cmocka_unit_test(test_winch_limits),
      cmocka_unit_test(test_winch_ramp_held_at_its_mean),
      cmocka_unit_test(test_slew_open_and_closed_loop),
      cmocka_unit_test(test_emax_pmax_grow_with_wind),
      cmocka_unit_test(test_pmax_not_in_start_transient),
      cmocka_unit_test(test_gain_schedule_sectors),
      cmocka_unit_test(test_derivative_modes_agree_on_fixed_target),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
