/* tests/test_rigid.c - the 6-DOF rigid body (streamlined aerostat), sim/rigid.h. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>

#include "api/scenario.h"
#include "sim/consts.h"
#include "sim/integrate.h"
#include "sim/rigid.h"
#include "sim/run.h"
#include "sim/statics.h"
#include "sim/system.h"
#include "tests/models.h"
#include "tests/support.h"

#define LAMB_REL     0.01  /* Lamb's k1 k2 k' at fineness 2 and 4 (issue: 1%) (-) */
#define ZERO_REL     1e-12 /* zero-incidence normal force / moment vs the axial force (-) */
#define SYM_REL      1e-12 /* mirror symmetry in alpha and beta (-) */
#define PLANE_REL    1e-9  /* pitch-plane loads vs sim_aero_eval (-) */
#define CONT_REL     0.03  /* largest jump between 0.25 deg neighbours / load scale (-) */
#define FREE_REL     1e-9  /* free body: energy and momentum drift over 20 s, RK4 1 ms (-) */
#define QUAT_TOL     1e-9  /* | |q| - 1 | after 20 s (-) */
#define WEATHER_FRAC 0.2   /* LAR: yaw error after 200 s / initial (-) */
#define DECAY_FRAC   0.5   /* late pitch amplitude / early amplitude (-) */
#define STEADY_RAD   (0.25 * SIM_DEG) /* attitude spread over 180-200 s of a steady run */
#define ROTARY_REL   1e-6 /* hull rotary loads: closed form vs quadrature of the local model */
#define LATERAL_FRAC 0.5  /* single tether, 5 m/s: late yaw amplitude / early amplitude (-) */

static double wrap(double a) {
  while (a > SIM_PI)
    a -= 2 * SIM_PI;
  while (a < -SIM_PI)
    a += 2 * SIM_PI;
  return a;
}

/* Lamb's table (Hydrodynamics §373); test_hull.c checks the whole table to 0.25%. */
static void test_lamb_fineness_2_and_4(void **state) {
  (void)state;
  static const double tab[2][4] = {{2.0, 0.210, 0.702, 0.240}, {4.0, 0.082, 0.860, 0.608}};
  for (int i = 0; i < 2; i++) {
    double k1, k3, kr;
    sim_hull_lamb(tab[i][0], &k1, &k3, &kr);
    assert_rel(k1, tab[i][1], LAMB_REL);
    assert_rel(k3, tab[i][2], LAMB_REL);
    assert_rel(kr, tab[i][3], LAMB_REL);
  }
}

/* One free rigid body, attachment at B unless moved, no lines. */
typedef struct one_body {
  sim_system_def def;
  sim_point_def pt;
  sim_rigid_def rd;
  sim_model *m;
  sim_data *d;
} one_body;

static void cross4(sim_rigid_def *rd) { /* four fins in a + */
  rd->aero.n_fins = 4;
  for (int i = 0; i < 4; i++) {
    sim_fin_def *f = &rd->aero.fins[i];
    *f = sim_default_fin_def();
    f->area_m2 = 40.0;
    f->span_m = 6.0;
    f->x_ac_m = 0.85 * rd->hull.length_m;
    f->dihedral_rad = i * 0.5 * SIM_PI;
  }
  rd->aero.hull_cd0 = 0.03;
  rd->aero.fin_cd0 = 0.01;
}

static void one_body_make(one_body *b, int cross_fins) {
  b->def = sim_default_system_def();
  tm_lar_rigid(&b->rd, b->def.gravity_m_s2);
  memset(b->rd.attach_m, 0, sizeof b->rd.attach_m);
  if (cross_fins) cross4(&b->rd);
  b->pt = sim_default_point_def();
  snprintf(b->pt.name, SIM_NAME_MAX, "aerostat");
  b->pt.pos_m[2] = 300.0;
  b->pt.mass_kg = 4539.0;
  b->pt.rigid = &b->rd;
  b->def.n_points = 1;
  b->def.points = &b->pt;
}

static void one_body_build(one_body *b) {
  support_build(&b->def, &b->m, &b->d);
}

static void one_body_free(one_body *b) {
  support_release(b->m, b->d);
}

static void loads(const sim_rigid *r, double alpha, double beta, double f[3], double mo[3]) {
  /* body moving forward at 20 m/s relative to the air, wind at alpha (nose up) and beta */
  double v[3] = {20 * cos(alpha) * cos(beta), -20 * sin(beta), -20 * sin(alpha) * cos(beta)};
  double w[3] = {0, 0, 0};
  sim_rigid_air_loads(r, 1.2, v, w, f, mo);
}

static void test_zero_incidence(void **state) {
  (void)state;
  one_body b;
  one_body_make(&b, 1);
  one_body_build(&b);
  double f[3], mo[3];
  loads(&b.m->rigids[0], 0.0, 0.0, f, mo);
  double s = fabs(f[0]) * b.rd.hull.length_m;
  assert_true(f[0] < 0.0); /* drag aft */
  assert_near(f[1], 0.0, ZERO_REL * fabs(f[0]));
  assert_near(f[2], 0.0, ZERO_REL * fabs(f[0]));
  for (int j = 0; j < 3; j++)
    assert_near(mo[j], 0.0, ZERO_REL * s);
  one_body_free(&b);
}

static void test_symmetry_and_pitch_plane(void **state) {
  (void)state;
  one_body b;
  one_body_make(&b, 1);
  one_body_build(&b);
  const sim_rigid *r = &b.m->rigids[0];
  sim_hull h;
  sim_aero full;
  sim_error err;
  assert_int_equal(sim_hull_build(&b.rd.hull, &h, &err), 0);
  assert_int_equal(sim_aero_build(&b.rd.aero, &h, &full, &err), 0);
  double scale = 0.0;
  for (int k = -18; k <= 18; k++) {
    double al = k * 10.0 * SIM_DEG, f[3], mo[3], g[3], mg[3];
    loads(r, al, 0.0, f, mo);
    loads(r, -al, 0.0, g, mg);
    double s = fabs(f[0]) + fabs(f[2]) + 1.0;
    scale = fmax(scale, s);
    assert_near(g[0], f[0], SYM_REL * s);
    assert_near(g[2], -f[2], SYM_REL * s);
    assert_near(mg[1], -mo[1], SYM_REL * s * h.length_m);
    /* sideslip: the same loads turned by -90 deg about x (z -> y, y -> -z; four equal fins) */
    double fb[3], mb[3];
    loads(r, 0.0, al, fb, mb);
    assert_near(fb[0], f[0], 1e-9 * s);
    assert_near(fb[1], f[2], 1e-9 * s);
    assert_near(mb[2], -mo[1], 1e-9 * s * h.length_m);
    /* pitch plane: the 2-D Jones-DeLaurier model of sim/aero, moved from the nose to B */
    sim_aero_coef c;
    sim_aero_eval(&full, al, 0.0, &c);
    double q = 0.5 * 1.2 * 400.0 * full.ref_area_m2;
    double fx = -q * c.cx, fz = q * c.cz, xn = h.x_cb_m;  /* nose at body x = x_B */
    double my = -q * full.length_m * c.cm + (-(xn * fz)); /* nose-up = -y; r_nose x F */
    assert_near(f[0], fx, PLANE_REL * s);
    assert_near(f[2], fz, PLANE_REL * s);
    assert_near(mo[1], my, PLANE_REL * s * h.length_m);
  }
  /* continuity over the full circle, alpha and a combined alpha + beta path */
  double prev[6] = {0}, jump = 0.0, big = 0.0;
  for (int k = 0; k <= 1440; k++) {
    double a = k * 0.25 * SIM_DEG, f[3], mo[3];
    loads(r, a, 0.3 * sin(a), f, mo);
    double cur[6] = {f[0], f[1], f[2], mo[0] / 40, mo[1] / 40, mo[2] / 40};
    for (int j = 0; j < 6; j++) {
      big = fmax(big, fabs(cur[j]));
      if (k) jump = fmax(jump, fabs(cur[j] - prev[j]));
      prev[j] = cur[j];
    }
  }
  assert_true(jump < CONT_REL * big);
  one_body_free(&b);
}

static void test_free_body_conserves(void **state) {
  (void)state;
  one_body b;
  one_body_make(&b, 0);
  b.def.gravity_m_s2 = 0.0;
  b.rd.aerodynamics = 0;
  b.rd.added_mass = 0;
  b.rd.cg_m[0] = 2.0;
  b.rd.cg_m[1] = 0.5;
  b.rd.inertia_kg_m2[0] = 2e5;
  b.rd.inertia_kg_m2[1] = 6e5;
  b.rd.inertia_kg_m2[2] = 7e5;
  one_body_build(&b);
  sim_model *m = b.m;
  sim_data *d = b.d;
  double *y = d->y;
  y[3] = 1.0;
  y[4] = -0.5;
  y[5] = 0.2;
  y[m->rigids[0].y0 + 4] = 0.3;
  y[m->rigids[0].y0 + 5] = 0.5;
  y[m->rigids[0].y0 + 6] = -0.2;
  sim_update_outputs(m, d);
  double p0[3], p1[3], e0 = sim_energy(m, d), e1;
  for (int pass = 0; pass < 2; pass++) {
    /* momentum m (v_O + R (omega x r_G)) */
    const sim_rigid *r = &m->rigids[0];
    const double *q = d->y + r->y0, *w = q + 4;
    double rot[9],
        wr[3] = {w[1] * r->r_g[2] - w[2] * r->r_g[1], w[2] * r->r_g[0] - w[0] * r->r_g[2],
                 w[0] * r->r_g[1] - w[1] * r->r_g[0]};
    double nq = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    double qn[4] = {q[0] / nq, q[1] / nq, q[2] / nq, q[3] / nq};
    sim_quat_to_matrix(qn, rot);
    double *p = pass ? p1 : p0;
    for (int j = 0; j < 3; j++)
      p[j] = r->mass *
             (d->y[3 + j] + rot[3 * j] * wr[0] + rot[3 * j + 1] * wr[1] + rot[3 * j + 2] * wr[2]);
    if (pass) break;
    for (int k = 0; k < 20000; k++)
      sim_integrator_rk4.step(m, d, 1e-3);
    sim_update_outputs(m, d);
    assert_near(nq, 1.0, QUAT_TOL);
  }
  e1 = sim_energy(m, d);
  assert_rel(e1, e0, FREE_REL);
  double pm = sqrt(p0[0] * p0[0] + p0[1] * p0[1] + p0[2] * p0[2]);
  for (int j = 0; j < 3; j++)
    assert_near(p1[j], p0[j], FREE_REL * pm);
  const double *q = d->y + m->rigids[0].y0;
  assert_near(sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]), 1.0, QUAT_TOL);
  one_body_free(&b);
}

/* A body on one 200 m tether from a ground anchor in a steady 10 m/s wind toward +X. */
typedef struct tethered {
  sim_system_def def;
  sim_point_def pts[2];
  sim_line_def line;
  sim_rigid_def rd;
  sim_model *m;
  sim_data *d;
} tethered;

static void tethered_make(tethered *t, double wind) {
  tm_lar_tethered(&t->def, t->pts, &t->line, &t->rd, wind);
}

static void tethered_build(tethered *t) {
  support_build(&t->def, &t->m, &t->d);
}

static void tethered_free(tethered *t) {
  support_release(t->m, t->d);
}

/* Runs to time t_end; returns the health check. */
static int run_to(tethered *t, double t_end, double dt) {
  sim_error err;
  while (t->d->t < t_end - 0.5 * dt) {
    sim_integrator_rk4.step(t->m, t->d, dt);
    if (fmod(t->d->t, 1.0) < dt) {
      sim_update_outputs(t->m, t->d);
      if (sim_check_state(t->m, t->d, &err)) {
        print_message("%s: %s\n", err.where, err.message);
        return -1;
      }
    }
  }
  sim_update_outputs(t->m, t->d);
  return sim_check_state(t->m, t->d, &err);
}

/* The hull's rotary terms (docs/model.md §16): the rate-dependent part of the loads of a
 * hull (no fins) equals a direct quadrature of the Jones-DeLaurier model with the local
 * crossflow of the rotating hull, v_c(s) = v_c(B) + (x_B - s) (0, r, -q): the potential part
 * -rho v_x cos(a/2) dk eta d(A v_c) up to x_h, the crossflow part -rho/2 Cdc 2 r |v_c(B)| v_c
 * over the hull; and it damps (the moment opposes the rate). */
static void test_hull_rotary_terms(void **state) {
  (void)state;
  one_body b;
  one_body_make(&b, 0);
  b.rd.aero.n_fins = 0;
  one_body_build(&b);
  const sim_rigid *r = &b.m->rigids[0];
  const sim_hull *h = &r->hull;
  const double rho = 1.2, vb[3] = {10.0, 0.7, -1.1}, w[3] = {0.0, 0.03, 0.05}, w0[3] = {0, 0, 0};
  /* sim_rigid_air_loads takes the velocity of O; give B's the same in both calls */
  double vo[3], wr[3], f1[3], m1[3], f0[3], m0[3];
  wr[0] = w[1] * r->r_b[2] - w[2] * r->r_b[1];
  wr[1] = w[2] * r->r_b[0] - w[0] * r->r_b[2];
  wr[2] = w[0] * r->r_b[1] - w[1] * r->r_b[0];
  for (int j = 0; j < 3; j++)
    vo[j] = vb[j] - wr[j];
  sim_rigid_air_loads(r, rho, vo, w, f1, m1);
  sim_rigid_air_loads(r, rho, vb, w0, f0, m0);
  double df[3], dm[3]; /* rate parts; moments moved from O to B */
  for (int j = 0; j < 3; j++)
    df[j] = f1[j] - f0[j];
  for (int j = 0; j < 3; j++) {
    int a = (j + 1) % 3, c = (j + 2) % 3;
    dm[j] = m1[j] - m0[j] - (r->r_b[a] * df[c] - r->r_b[c] * df[a]);
  }
  double vv = sqrt(vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]),
         ch = sqrt(0.5 * (1 + vb[0] / vv));
  double dke = r->aero.dk * r->aero.eta_k, cdc = b.rd.aero.hull_crossflow_cd;
  double cc = sqrt(vb[1] * vb[1] + vb[2] * vb[2]), wt[3] = {0.0, w[2], -w[1]};
  double xh = h->x_h_m, xb = h->x_cb_m, L = h->length_m, F[3] = {0, 0, 0}, M[3] = {0, 0, 0};
  const int n = 100000;
  for (int i = 0; i < n; i++) {
    double s0 = i * xh / n, s1 = (i + 1) * xh / n, r0 = sim_hull_radius(h, s0);
    double r1 = sim_hull_radius(h, s1), a0 = SIM_PI * r0 * r0, a1 = SIM_PI * r1 * r1;
    double xm = xb - 0.5 * (s0 + s1); /* station's body x from B */
    double fac = -rho * vb[0] * ch * dke * (a1 * (xb - s1) - a0 * (xb - s0));
    double t = (i + 0.5) * L / n, rt = sim_hull_radius(h, t), xt = xb - t;
    double fc = -0.5 * rho * cdc * 2.0 * rt * cc * xt * (L / n);
    for (int j = 1; j < 3; j++)
      F[j] += fac * wt[j] + fc * wt[j];
    M[1] -= xm * fac * wt[2] + xt * fc * wt[2];
    M[2] += xm * fac * wt[1] + xt * fc * wt[1];
  }
  print_message(
      "hull rotary: dF %.2f %.2f N (quadrature %.2f %.2f), dM_B %.1f %.1f N m (%.1f %.1f)\n", df[1],
      df[2], F[1], F[2], dm[1], dm[2], M[1], M[2]);
  double fs = fabs(F[1]) + fabs(F[2]), ms = fabs(M[1]) + fabs(M[2]);
  assert_true(fabs(df[0]) < 1e-9 * fs && fabs(dm[0]) < 1e-9 * ms);
  for (int j = 1; j < 3; j++) {
    assert_true(fabs(df[j] - F[j]) < ROTARY_REL * fs);
    assert_true(fabs(dm[j] - M[j]) < ROTARY_REL * ms);
    assert_true(dm[j] * w[j] < 0.0); /* damping in pitch and yaw */
  }
  one_body_free(&b);
}

/* Lateral stability on one tether. The LAR test body on a 200 m tether has a lateral
 * (sway-yaw-roll) mode that the hull's Munk moment and side force at B, 15 m above O, drive:
 * our linearisation (docs/model.md §16) finds it damped up to about 6 m/s and growing above
 * (+0.059 1/s at 10 m/s, tests/test_stability.c). At 5 m/s a yaw-rate kick must die out. */
static void test_lateral_stable_at_5_m_s(void **state) {
  (void)state;
  tethered t;
  tethered_make(&t, 5.0);
  tethered_build(&t);
  sim_statics_config sc = sim_default_statics_config();
  sim_statics_report rep;
  sim_error err;
  assert_int_equal(sim_statics_solve(t.m, t.d, &sc, &rep, &err), 0);
  t.d->y[t.m->rigids[0].y0 + 6] = 0.02; /* yaw rate kick (rad/s) */
  double early = 0.0, late = 0.0;
  while (t.d->t < 600.0) {
    assert_int_equal(run_to(&t, t.d->t + 1.0, 2e-3), 0);
    double e = fabs(wrap(t.d->rigid_out[0] - SIM_PI));
    if (t.d->t <= 150.0 && e > early) early = e;
    if (t.d->t > 450.0 && e > late) late = e;
  }
  print_message("single tether 5 m/s: yaw amplitude %.3f deg (0-150 s) -> %.3f deg (450-600 s)\n",
                early / SIM_DEG, late / SIM_DEG);
  assert_true(early > 0.1 * SIM_DEG);
  assert_true(late < LATERAL_FRAC * early);
  tethered_free(&t);
}

/* Weathercock: sideslip gives a yaw moment about O that turns the nose into the wind, and
 * the LAR streamlined aerostat started 30 deg off the wind turns back into it. */
static void test_weathercock(void **state) {
  (void)state;
  tethered t;
  tethered_make(&t, 10.0);
  tethered_build(&t);
  for (int k = -3; k <= 3; k++) {
    if (!k) continue;
    double beta = k * 10.0 * SIM_DEG, f[3], mo[3];
    loads(&t.m->rigids[0], 0.0, beta, f, mo);
    /* beta > 0: air from the right; the nose must turn right, a negative z moment */
    assert_true(mo[2] * beta < 0.0);
  }
  tethered_free(&t);
  sim_system_def def;
  tm_lar_streamlined(&def, 5.0);
  sim_rigid_def *rd = (sim_rigid_def *)(def.points + 5);
  rd->yaw_into_wind = 0;
  rd->euler0_rad[0] = SIM_PI + 30.0 * SIM_DEG; /* into the wind is psi = pi */
  sim_model *m;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  double e0 = fabs(wrap(d->rigid_out[0] - SIM_PI));
  for (int k = 0; k < 200000; k++)
    sim_integrator_rk4.step(m, d, 1e-3);
  sim_update_outputs(m, d);
  assert_int_equal(sim_check_state(m, d, &err), 0);
  double e1 = fabs(wrap(d->rigid_out[0] - SIM_PI));
  print_message("weathercock: yaw error %.2f -> %.2f deg\n", e0 / SIM_DEG, e1 / SIM_DEG);
  assert_true(e1 < WEATHER_FRAC * e0);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

static void test_pitch_decays(void **state) {
  (void)state;
  tethered t;
  tethered_make(&t, 10.0);
  tethered_build(&t);
  /* settle, then kick the pitch rate and compare the early and late swings */
  assert_int_equal(run_to(&t, 150.0, 2e-3), 0);
  t.d->y[t.m->rigids[0].y0 + 5] += 0.05; /* body y rate (rad/s): nose down */
  double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9}, t0 = t.d->t;
  for (int w = 0; w < 2; w++) {
    double t_end = t0 + (w ? 150.0 : 30.0);
    if (w) assert_int_equal(run_to(&t, t0 + 120.0, 2e-3), 0);
    while (t.d->t < t_end) {
      assert_int_equal(run_to(&t, t.d->t + 0.5, 2e-3), 0);
      lo[w] = fmin(lo[w], t.d->rigid_out[1]);
      hi[w] = fmax(hi[w], t.d->rigid_out[1]);
    }
  }
  print_message("pitch swing %.3f deg early, %.3f deg late\n", (hi[0] - lo[0]) / SIM_DEG,
                (hi[1] - lo[1]) / SIM_DEG);
  assert_true(hi[1] - lo[1] < DECAY_FRAC * (hi[0] - lo[0]));
  tethered_free(&t);
}

static void test_lar_streamlined_steady(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_streamlined(&def, 5.0);
  sim_model *m;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
  for (int k = 0; k < 200000; k++) {
    sim_integrator_rk4.step(m, d, 1e-3);
    if (k % 1000 == 999) {
      sim_update_outputs(m, d);
      assert_int_equal(sim_check_state(m, d, &err), 0);
      if (k >= 180000)
        for (int j = 0; j < 3; j++) {
          double a = j == 0 ? wrap(d->rigid_out[0] - SIM_PI) : d->rigid_out[j];
          lo[j] = fmin(lo[j], a);
          hi[j] = fmax(hi[j], a);
        }
    }
  }
  print_message("LAR streamlined: psi %.2f theta %.2f phi %.2f deg, alpha %.2f deg\n",
                d->rigid_out[0] / SIM_DEG, d->rigid_out[1] / SIM_DEG, d->rigid_out[2] / SIM_DEG,
                d->rigid_out[3] / SIM_DEG);
  print_message("spread over the last 20 s: %.4f %.4f %.4f deg\n", (hi[0] - lo[0]) / SIM_DEG,
                (hi[1] - lo[1]) / SIM_DEG, (hi[2] - lo[2]) / SIM_DEG);
  for (int j = 0; j < 3; j++)
    assert_true(hi[j] - lo[j] < STEADY_RAD);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
}

#define FOLLOW_MIN_RAD (270.0 * SIM_DEG) /* heading turn by the end of a 360-deg wind turn */

/* The wind turns through 360 deg in 120 s at 10 m/s (a measured series, no mean wind). */
static void test_wind_reversal_360(void **state) {
  (void)state;
  enum { NS = 121 };
  double ts[NS], us[NS], vs[NS];
  for (int i = 0; i < NS; i++) {
    double a = 2 * SIM_PI * i / (NS - 1);
    ts[i] = 30.0 + i;
    us[i] = 5.0 * cos(a);
    vs[i] = 5.0 * sin(a);
  }
  tethered t;
  tethered_make(&t, 0.0);
  t.def.wind.series.n = NS;
  t.def.wind.series.t_s = ts;
  t.def.wind.series.u_m_s = us;
  t.def.wind.series.v_m_s = vs;
  t.def.wind.series.convection_m_s = 0.0;
  tethered_build(&t);
  double psi_prev = t.d->rigid_out[0], turned = 0.0;
  /* the recorded heading channel is unwrapped: it follows the turn continuously */
  sim_channels *ch = sim_channels_create(t.m);
  double *row = calloc((size_t)ch->n, sizeof(double));
  int k_psi = -1;
  for (int k = 0; k < ch->n; k++)
    if (ch->ch[k].kind == SIM_CH_RIGID && ch->ch[k].comp == 0) k_psi = k;
  assert_true(k_psi >= 0);
  sim_update_outputs(t.m, t.d);
  sim_channels_eval(t.m, t.d, ch, row);
  double psi_ch0 = row[k_psi], psi_ch = psi_ch0;
  double turned_150 = 0.0; /* at the end of the wind's turn */
  while (t.d->t < 250.0) {
    assert_int_equal(run_to(&t, t.d->t + 1.0, 2e-3), 0);
    turned += wrap(t.d->rigid_out[0] - psi_prev);
    if (t.d->t < 150.5) turned_150 = turned;
    psi_prev = t.d->rigid_out[0];
    sim_update_outputs(t.m, t.d);
    sim_channels_eval(t.m, t.d, ch, row);
    assert_true(fabs(row[k_psi] - psi_ch) < 1.0); /* no 2 pi jumps */
    psi_ch = row[k_psi];
  }
  print_message("wind reversal: heading turned %.1f deg by 150 s (the wind 360), %.1f deg by "
                "250 s; unwrapped channel moved %.1f deg\n",
                turned_150 / SIM_DEG, turned / SIM_DEG, (psi_ch - psi_ch0) / SIM_DEG);
  /* followed through the turn: at its end the heading has turned the wind's 360 deg less at
   * most the amplitude of this geometry's lateral swing on a single 200 m tether (a limit
   * cycle of +-50 to +-85 deg sideslip also in a steady wind, docs/model.md §16 "Limits"),
   * which afterwards can slip a whole turn either way: the count at 250 s is no measure */
  assert_true(turned_150 > FOLLOW_MIN_RAD);
  assert_near(psi_ch - psi_ch0, turned, 1e-9);
  free(row);
  sim_channels_free(ch);
  tethered_free(&t);
}

#define TABLE_REL 0.01 /* table sampled from the estimate vs the estimate, off-grid (issue) */

/* A coefficient table sampled from the hull + fin estimate (alpha -30..30 deg by 1, beta
 * -14..14 by 2, with a station at beta = 0: a fin's chordwise force (the attached lift's
 * leading-edge suction and its induced drag) grows with beta^2 there, a curvature that an
 * interval straddling beta = 0 would interpolate as a 1-deg^2 error) reproduces the estimated
 * loads between its stations. */
static void test_coef_table_reproduces_estimate(void **state) {
  (void)state;
  one_body e, t;
  one_body_make(&e, 0);
  e.rd.attach_m[0] = 12.0;
  e.rd.attach_m[2] = -15.0;
  one_body_build(&e);
  const sim_rigid *re = &e.m->rigids[0];
  sim_coef_table *tab = calloc(1, sizeof *tab);
  assert_non_null(tab);
  double al_st[61], be_st[15]; /* beta with a station at 0: the fins' chordwise force
                                  grows with beta^2 */
  for (int ia = 0; ia < 61; ia++)
    al_st[ia] = (-30.0 + ia) * SIM_DEG;
  for (int ib = 0; ib < 15; ib++)
    be_st[ib] = (-14.0 + 2.0 * ib) * SIM_DEG;
  tm_coef_from_estimate(re, 61, al_st, 15, be_st, tab);
  one_body_make(&t, 0);
  t.rd.attach_m[0] = 12.0;
  t.rd.attach_m[2] = -15.0;
  t.rd.coef_table = tab;
  one_body_build(&t);
  assert_null(t.m->points[0].rigid->coef_table); /* copied, not kept */
  free(tab);
  const double al[] = {-27.4, -17.3, -4.6, 0.4, 3.3, 11.7, 24.2}, be[] = {-9.1, 0.0, 1.7, 6.5};
  double worst_f = 0.0, worst_m = 0.0;
  for (size_t i = 0; i < sizeof al / sizeof al[0]; i++)
    for (size_t j = 0; j < sizeof be / sizeof be[0]; j++) {
      double fe[3], me[3], ft[3], mt[3];
      loads(re, al[i] * SIM_DEG, be[j] * SIM_DEG, fe, me);
      loads(&t.m->rigids[0], al[i] * SIM_DEG, be[j] * SIM_DEG, ft, mt);
      double df = 0, dm = 0, nf = 0, nm = 0;
      for (int k = 0; k < 3; k++) {
        df += (ft[k] - fe[k]) * (ft[k] - fe[k]);
        dm += (mt[k] - me[k]) * (mt[k] - me[k]);
        nf += fe[k] * fe[k];
        nm += me[k] * me[k];
      }
      worst_f = fmax(worst_f, sqrt(df / nf));
      worst_m = fmax(worst_m, sqrt(dm / nm));
    }
  print_message("coefficient table vs estimate: force %.2e, moment about O %.2e relative\n",
                worst_f, worst_m);
  assert_true(worst_f <= TABLE_REL);
  assert_true(worst_m <= TABLE_REL);
  one_body_free(&e);
  one_body_free(&t);
  /* a bad table is refused */
  sim_coef_table *bad = calloc(1, sizeof *bad);
  assert_non_null(bad);
  bad->n_alpha = 2;
  bad->n_beta = 1;
  bad->alpha_rad[0] = 0.1;
  bad->alpha_rad[1] = 0.1;
  bad->ref_area_m2 = bad->ref_length_m = 1.0;
  sim_error err;
  memset(&err, 0, sizeof err);
  assert_int_equal(sim_coef_table_check(bad, &err), SIM_EINVAL);
  assert_non_null(strstr(err.message, "alpha"));
  free(bad);
}

#define RATE_EXACT 1e-12 /* table rate loads vs their formula (rounding only) (-) */
#define RATE_REL   0.05  /* sampled rate table: error of the rate part of the loads / that part */

/* A table of zero static coefficients on a 3 x 2 grid with the given rate coefficients
 * (rate_mask bits set for those of mask), each rate coefficient k at station i equal to
 * vals[k] + 0.01 i (so the bilinear weights matter). */
static sim_coef_table *rate_table(int mask, const double vals[SIM_COEF_NRATE]) {
  sim_coef_table *t = calloc(1, sizeof *t);
  assert_non_null(t);
  t->n_alpha = 3;
  t->n_beta = 2;
  t->alpha_rad[0] = -20.0 * SIM_DEG;
  t->alpha_rad[1] = 0.0;
  t->alpha_rad[2] = 20.0 * SIM_DEG;
  t->beta_rad[0] = -10.0 * SIM_DEG;
  t->beta_rad[1] = 10.0 * SIM_DEG;
  t->ref_area_m2 = 300.0;
  t->ref_length_m = 40.0;
  t->rate_mask = mask;
  for (int k = 0; k < SIM_COEF_NRATE; k++)
    for (int i = 0; i < 6; i++)
      t->rate[k][i] = vals[k] + 0.01 * i;
  return t;
}

/* The body of one_body (attachment at B: moments about O are about B) flying on table t. */
static void table_body(one_body *b, const sim_coef_table *t) {
  one_body_make(b, 0);
  b->rd.coef_table = t;
  one_body_build(b);
}

/* The rate coefficients of a table (sim/rigid.h): a pure yaw rate on a table with only Cn_r
 * gives the yawing moment q S l Cn_r r^ and nothing else; each rate coefficient adds to its
 * own force or moment in proportion to its own nondimensional rate (p^, q^ nose-up, r^);
 * a negative Cm_q (Cn_r, Cl_p) opposes the rate; absent rate coefficients are zero. */
static void test_coef_table_rates(void **state) {
  (void)state;
  const double rho = 1.1, V = 15.0;
  /* only Cn_r, flying straight (alpha = beta = 0: Cn_r there is the mean of the stations at
     alpha 0, 0.5 (-0.2 + 0.01) + 0.5 (-0.2 + 0.04) = -0.175) with a yaw rate */
  const double only_cn[SIM_COEF_NRATE] = {0, 0, 0, 0, 0, 0, -0.2};
  sim_coef_table *t = rate_table(1 << SIM_COEF_CN_R, only_cn);
  one_body b;
  table_body(&b, t);
  const sim_rigid *r = &b.m->rigids[0];
  assert_near(r->r_b[0], 0.0, 0.0); /* O = B */
  const double v[3] = {V, 0.0, 0.0}, w[3] = {0.0, 0.0, 0.04};
  double f[3], mo[3];
  sim_rigid_air_loads(r, rho, v, w, f, mo);
  const double qsl = 0.5 * rho * V * V * 300.0 * 40.0, rh = 0.04 * 40.0 / (2.0 * V);
  const double expect = qsl * -0.175 * rh;
  print_message("table with Cn_r only: yaw rate 0.04 rad/s at 15 m/s, N %.6f N m (q S l Cn_r r^ "
                "%.6f)\n",
                mo[2], expect);
  assert_rel(mo[2], expect, RATE_EXACT);
  assert_true(mo[2] * w[2] < 0.0); /* Cn_r < 0 damps */
  for (int j = 0; j < 3; j++)
    assert_near(f[j], 0.0, RATE_EXACT * fabs(expect) / 40.0);
  assert_near(mo[0], 0.0, RATE_EXACT * fabs(expect));
  assert_near(mo[1], 0.0, RATE_EXACT * fabs(expect));
  /* and no other rate moves it: a roll and a pitch rate give nothing (absent = zero) */
  const double w2[3] = {0.05, -0.03, 0.0};
  sim_rigid_air_loads(r, rho, v, w2, f, mo);
  for (int j = 0; j < 3; j++) {
    assert_near(f[j], 0.0, 0.0);
    assert_near(mo[j], 0.0, 0.0);
  }
  one_body_free(&b);
  free(t);

  /* all seven at an off-grid incidence with all three rates: each term where it belongs */
  const double vals[SIM_COEF_NRATE] = {0.011, -0.007, 0.43, 0.52, -0.15, -0.21, -0.19};
  t = rate_table(SIM_COEF_RATES_ALL, vals);
  table_body(&b, t);
  r = &b.m->rigids[0];
  const double al = 7.0 * SIM_DEG, be = -3.0 * SIM_DEG;
  const double va[3] = {V * cos(be) * cos(al), -V * sin(be), -V * cos(be) * sin(al)};
  const double w3[3] = {0.02, 0.03, -0.05}; /* p, q_y (nose-down), r (rad/s) */
  sim_rigid_air_loads(r, rho, va, w3, f, mo);
  double cr[SIM_COEF_NRATE];
  sim_coef_table_eval_rates(t, al, be, cr);
  const double h = 40.0 / (2.0 * V), ph = h * w3[0], qh = -h * w3[1], rh3 = h * w3[2];
  const double qs = 0.5 * rho * V * V * 300.0;
  const double fe[3] = {-qs * (cr[SIM_COEF_CX_Q] * qh + cr[SIM_COEF_CX_R] * rh3),
                        qs * cr[SIM_COEF_CY_R] * rh3, qs * cr[SIM_COEF_CZ_Q] * qh};
  const double me[3] = {qs * 40.0 * cr[SIM_COEF_CL_P] * ph, -qs * 40.0 * cr[SIM_COEF_CM_Q] * qh,
                        qs * 40.0 * cr[SIM_COEF_CN_R] * rh3};
  for (int j = 0; j < 3; j++) {
    assert_rel(f[j], fe[j], RATE_EXACT);
    assert_rel(mo[j], me[j], RATE_EXACT);
  }
  /* the bilinear value of a rate coefficient: CY_r at (7, -3) deg from its four stations */
  const double wa = 7.0 / 20.0, wb = 7.0 / 20.0; /* beta -3 in [-10, 10] */
  const double *cy = t->rate[SIM_COEF_CY_R];
  assert_rel(cr[SIM_COEF_CY_R],
             (1 - wb) * ((1 - wa) * cy[1] + wa * cy[2]) + wb * ((1 - wa) * cy[4] + wa * cy[5]),
             RATE_EXACT);
  /* signs: a nose-up pitch rate (q_y < 0) against a negative Cm_q gives a nose-down moment
     (+y) and, with CZ_q > 0, an upward force; a roll rate against Cl_p < 0 a moment against it */
  assert_true(w3[1] > 0.0 && qh < 0.0 && mo[1] * w3[1] < 0.0);
  const double wup[3] = {0.0, -0.03, 0.0};
  sim_rigid_air_loads(r, rho, va, wup, f, mo);
  assert_true(mo[1] > 0.0); /* nose-down: opposes the nose-up rate */
  assert_true(f[2] > 0.0);  /* CZ_q > 0: up */
  assert_true(f[0] < 0.0);  /* CX_q > 0: aft */
  assert_true(w3[0] * me[0] < 0.0);
  one_body_free(&b);
  /* a table whose rate_mask names no coefficient, or a non-finite given one, is refused;
     a non-finite rate coefficient that is not given is not read */
  sim_error err;
  memset(&err, 0, sizeof err);
  t->rate_mask = SIM_COEF_RATES_ALL + 1;
  assert_int_equal(sim_coef_table_check(t, &err), SIM_EINVAL);
  assert_non_null(strstr(err.message, "rate_mask"));
  t->rate_mask = SIM_COEF_RATES_ALL & ~(1 << SIM_COEF_CL_P);
  t->rate[SIM_COEF_CL_P][2] = NAN;
  assert_int_equal(sim_coef_table_check(t, &err), 0);
  t->rate_mask = SIM_COEF_RATES_ALL;
  assert_int_equal(sim_coef_table_check(t, &err), SIM_EINVAL);
  assert_non_null(strstr(err.message, "rate coefficients must be finite"));
  free(t);
}

/* Coefficients (sim_coef_table's signs, moments about B) of the loads on r moving at vb
 * relative to the air at B with the rates w; rho 1.2, S 368, l 40. */
static void coefs_at_b(const sim_rigid *r, const double vb[3], const double w[3],
                       double c[SIM_COEF_N]) {
  const double qs = 0.5 * 1.2 * (vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]) * 368.0;
  tm_estimate_coefs(r, 1.2, qs, 40.0, vb, w, c);
}

/* The hull + fin estimate sampled with its rate coefficients (tests/models.c) reproduces the
 * rate-dependent part of the estimate's loads between the stations, in the forces and
 * moments the seven rate coefficients act on (a yaw rate: CX CY Cn; a pitch rate: CX CZ Cm;
 * a roll rate: Cl); what the estimate puts elsewhere (cross derivatives such as Cn_p, CZ_r,
 * which seed 002's set has no place for) is measured and printed. Asserted within 10 deg of
 * incidence and sideslip: beyond, the fins reach their stall (§14.2) and the loads are no longer
 * linear over the test's 0.02 rate^ (25% off at -27 deg, printed). The sampled damping
 * coefficients have the damping sign everywhere on the grid. */
static void test_sampled_rates_reproduce_estimate(void **state) {
  (void)state;
  one_body e, t;
  one_body_make(&e, 0);
  e.rd.attach_m[0] = 12.0;
  e.rd.attach_m[2] = -15.0;
  one_body_build(&e);
  const sim_rigid *re = &e.m->rigids[0];
  sim_coef_table *tab = calloc(1, sizeof *tab);
  assert_non_null(tab);
  double al_st[31], be_st[16];
  for (int ia = 0; ia < 31; ia++)
    al_st[ia] = (-30.0 + 2.0 * ia) * SIM_DEG;
  for (int ib = 0; ib < 16; ib++)
    be_st[ib] = (-30.0 + 4.0 * ib) * SIM_DEG;
  tm_coef_from_estimate(re, 31, al_st, 16, be_st, tab);
  assert_int_equal(tab->rate_mask, SIM_COEF_RATES_ALL);
  /* damping signs where the fins' flow is attached (|alpha|, |beta| <= 14 deg; beyond, with
     the fins stalled (§14.2, onset 25 deg local), their lift slope and so their damping turn) */
  int wrong_sign = 0, checked = 0;
  for (int i = 0; i < 31 * 16; i++) {
    if (fabs(al_st[i % 31]) > 14.0 * SIM_DEG + 1e-9 || fabs(be_st[i / 31]) > 14.0 * SIM_DEG + 1e-9)
      continue;
    checked++;
    wrong_sign += !(tab->rate[SIM_COEF_CL_P][i] < 0.0) + !(tab->rate[SIM_COEF_CM_Q][i] < 0.0) +
                  !(tab->rate[SIM_COEF_CN_R][i] < 0.0) + !(tab->rate[SIM_COEF_CZ_Q][i] > 0.0) +
                  !(tab->rate[SIM_COEF_CY_R][i] > 0.0);
  }
  assert_true(checked >= 100);
  assert_int_equal(wrong_sign, 0);
  const int k0 = 8 * 31 + 15; /* beta 2, alpha 0 deg */
  print_message("sampled rate coefficients at alpha 0, beta 2 deg: CX_q %.2g CX_r %.2g CY_r %.4f "
                "CZ_q %.4f Cl_p %.4f Cm_q %.4f Cn_r %.4f\n",
                tab->rate[SIM_COEF_CX_Q][k0], tab->rate[SIM_COEF_CX_R][k0],
                tab->rate[SIM_COEF_CY_R][k0], tab->rate[SIM_COEF_CZ_Q][k0],
                tab->rate[SIM_COEF_CL_P][k0], tab->rate[SIM_COEF_CM_Q][k0],
                tab->rate[SIM_COEF_CN_R][k0]);
  one_body_make(&t, 0);
  t.rd.attach_m[0] = 12.0;
  t.rd.attach_m[2] = -15.0;
  t.rd.coef_table = tab;
  one_body_build(&t);
  free(tab);
  const sim_rigid *rt = &t.m->rigids[0];
  /* the coefficients each rate acts on in the table */
  static const int acts[3][SIM_COEF_N] = {
      {0, 0, 0, 1, 0, 0}, {1, 0, 1, 0, 1, 0}, {1, 1, 0, 0, 0, 1}};
  const double al[] = {-27.4, -17.3, -4.6, 0.4, 3.3, 11.7, 24.2}, be[] = {-23.0, -9.1, 0.0, 6.5};
  const double z[3] = {0.0, 0.0, 0.0};
  double worst = 0.0, cross = 0.0, cross_small = 0.0; /* cross_small: |alpha|, |beta| < 10 */
  double worst_small = 0.0;                           /* worst with |alpha|, |beta| < 10 */
  double cross_axis[3] = {0.0, 0.0, 0.0};             /* by rate axis p, q, r */
  for (size_t i = 0; i < sizeof al / sizeof al[0]; i++)
    for (size_t j = 0; j < sizeof be / sizeof be[0]; j++)
      for (int x = 0; x < 3; x++)
        for (int sg = -1; sg <= 1; sg += 2) {
          const double a = al[i] * SIM_DEG, b = be[j] * SIM_DEG;
          const double vb[3] = {20 * cos(a) * cos(b), -20 * sin(b), -20 * sin(a) * cos(b)};
          double w[3] = {0.0, 0.0, 0.0}; /* a nondimensional rate of 0.02 (l = 41.94 m) */
          w[x] = sg * 0.02 * 2.0 * 20.0 / 41.94;
          double ce[SIM_COEF_N], ce0[SIM_COEF_N], ct[SIM_COEF_N], ct0[SIM_COEF_N];
          coefs_at_b(re, vb, w, ce);
          coefs_at_b(re, vb, z, ce0);
          coefs_at_b(rt, vb, w, ct);
          coefs_at_b(rt, vb, z, ct0); /* the rate parts: the static interpolation out */
          double part = 0.0, err = 0.0, all = 0.0, other = 0.0;
          for (int k = 0; k < SIM_COEF_N; k++) {
            const double de = ce[k] - ce0[k], dt = ct[k] - ct0[k];
            all += de * de;
            if (acts[x][k]) {
              part = fmax(part, fabs(de));
              err = fmax(err, fabs(dt - de));
            } else {
              other += de * de;
              assert_near(dt, 0.0, 1e-15); /* the table has nothing there */
            }
          }
          worst = fmax(worst, err / part);
          if (fabs(al[i]) < 10.0 && fabs(be[j]) < 10.0) worst_small = fmax(worst_small, err / part);
          cross = fmax(cross, sqrt(other / all));
          cross_axis[x] = fmax(cross_axis[x], sqrt(other / all));
          if (fabs(al[i]) < 10.0 && fabs(be[j]) < 10.0)
            cross_small = fmax(cross_small, sqrt(other / all));
        }
  print_message(
      "rate part of the loads at 0.02 rate^, alpha -27..24, beta -23..7 deg: the sampled "
      "table is off by at most %.4f of it where its coefficients act (%.4f within 10 deg, "
      "tolerance %.2f); "
      "the estimate's cross-coupled share (no place in the table) up to %.3f (%.3f "
      "within 10 deg; by rate p %.3f, q %.3f, r %.3f)\n",
      worst, worst_small, RATE_REL, cross, cross_small, cross_axis[0], cross_axis[1],
      cross_axis[2]);
  assert_true(worst_small <= RATE_REL);
  one_body_free(&e);
  one_body_free(&t);
}

#define FIN_6DOF_REL 1e-9 /* one fin of the 6-DOF body vs sim_aero_fin_eval at its local flow */

/* One fin at an arbitrary roll position on the rotating body: the loads with the fin less the
 * loads without it are q_i S (cn n - ca e_x) at the fin's local incidence and airspeed (from
 * v + omega x r_i), with the moment r_i x F about O; r_i and n from the geometry. */
static void test_single_fin_matches_polar(void **state) {
  (void)state;
  one_body with, bare;
  one_body_make(&with, 0);
  with.rd.attach_m[0] = 12.0;
  with.rd.attach_m[2] = -15.0;
  with.rd.aero.hull_cd0 = 0.03;
  with.rd.aero.fin_cd0 = 0.01;
  with.rd.aero.n_fins = 1;
  const double phi = 37.0 * SIM_DEG;
  with.rd.aero.fins[0].dihedral_rad = phi;
  bare = with;
  bare.rd.aero.n_fins = 0;
  one_body_build(&with);
  bare.pt.rigid = &bare.rd;
  bare.def.points = &bare.pt;
  one_body_build(&bare);
  sim_hull h;
  sim_aero full;
  assert_int_equal(sim_hull_build(&with.rd.hull, &h, NULL), 0);
  assert_int_equal(sim_aero_build(&with.rd.aero, &h, &full, NULL), 0);
  const sim_fin_def *fd = &with.rd.aero.fins[0];
  double rho_f = sim_hull_radius(&h, fd->x_ac_m) + 0.5 * fd->span_m;
  double ri[3] = {h.x_cb_m - fd->x_ac_m - 12.0, rho_f * cos(phi), rho_f * sin(phi) + 15.0};
  double ni[3] = {0.0, -sin(phi), cos(phi)}, w[3] = {0.02, -0.05, 0.03};
  double worst = 0.0;
  for (int k = 0; k < 72; k++) {
    double al = k * 5.0 * SIM_DEG, be = 0.4 * sin(3.0 * al);
    double v[3] = {20 * cos(al) * cos(be), -20 * sin(be), -20 * sin(al) * cos(be)};
    double f1[3], m1[3], f0[3], m0[3];
    sim_rigid_air_loads(&with.m->rigids[0], 1.2, v, w, f1, m1);
    sim_rigid_air_loads(&bare.m->rigids[0], 1.2, v, w, f0, m0);
    double vi[3] = {v[0] + w[1] * ri[2] - w[2] * ri[1], v[1] + w[2] * ri[0] - w[0] * ri[2],
                    v[2] + w[0] * ri[1] - w[1] * ri[0]};
    double vx = vi[0], vn = vi[1] * ni[1] + vi[2] * ni[2], q = 0.5 * 1.2 * (vx * vx + vn * vn);
    sim_aero_fin_coef c;
    sim_aero_fin_eval(&full, 0, atan2(-vn, vx), 0.0, &c);
    double qs = q * fd->area_m2;
    double fe[3] = {-qs * c.ca, qs * c.cn * ni[1], qs * c.cn * ni[2]};
    double me[3] = {ri[1] * fe[2] - ri[2] * fe[1], ri[2] * fe[0] - ri[0] * fe[2],
                    ri[0] * fe[1] - ri[1] * fe[0]};
    double scale = 0.5 * 1.2 * 400.0 * fd->area_m2;
    for (int j = 0; j < 3; j++) {
      assert_near(f1[j] - f0[j], fe[j], FIN_6DOF_REL * scale);
      assert_near(m1[j] - m0[j], me[j], FIN_6DOF_REL * scale * h.length_m);
      worst = fmax(worst, fabs(f1[j] - f0[j] - fe[j]) / scale);
    }
  }
  print_message("one fin at roll 37 deg, rotating body, 0-355 deg: worst force error %.1e of q S\n",
                worst);
  one_body_free(&with);
  one_body_free(&bare);
}

/* Network statics of the LAR streamlined system in a steady wind with the fins' induced
 * drag (e = 0.9), without it (e = infinity) and doubled (e = 0.45); returns the aerostat's
 * downwind x (m) and sets its pitch (rad). */
static double lar_blow_by(double wind, double e, double *theta) {
  sim_system_def def;
  tm_lar_streamlined(&def, wind);
  sim_rigid_def *rd = (sim_rigid_def *)(def.points + 5);
  rd->aero.fin_span_eff = e;
  sim_model *m;
  sim_error err;
  assert_int_equal(sim_model_create(&def, &m, &err), 0);
  sim_data *d = sim_data_create(m);
  sim_statics_config sc = sim_default_statics_config();
  sim_statics_report rep;
  int rc = sim_statics_solve(m, d, &sc, &rep, &err);
  if (rc) print_message("%s: %s\n", err.where, err.message);
  assert_int_equal(rc, 0);
  assert_int_equal(rep.method, SIM_STATICS_NEWTON);
  double x = sim_point_pos(m, d, 4)[0];
  *theta = d->rigid_out[1];
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
  return x;
}

/* BLOW_SMALL_FRAC: at 4 deg the two lifting fins' induced drag is ~2% of the aerostat's
 * (hand: 2 x 120 m^2 x 0.212 x (0.433 x 2.247 x 3.55 deg)^2 = 0.18 m^2 of ~10 m^2). */
#define BLOW_LINEAR_REL 0.05 /* doubling the induced drag doubles the extra blow-by (-) */
#define BLOW_SMALL_FRAC 0.05 /* extra blow-by / blow-by without induced drag (-) */

/* The induced drag adds to the downwind blow-by, a little, and in proportion to 1/e. */
static void test_induced_drag_blow_by(void **state) {
  (void)state;
  const double winds[] = {5.0, 10.0};
  for (int k = 0; k < 2; k++) {
    double th0, th1, th2;
    double x0 = lar_blow_by(winds[k], INFINITY, &th0);
    double x1 = lar_blow_by(winds[k], SIM_AERO_FIN_SPAN_EFF, &th1);
    double x2 = lar_blow_by(winds[k], 0.5 * SIM_AERO_FIN_SPAN_EFF, &th2);
    print_message("LAR %.0f m/s: aerostat x %.4f m without induced drag, %+.4f m with e = %.2f, "
                  "%+.4f m with e = %.2f; pitch %.3f %.3f %.3f deg\n",
                  winds[k], x0, x1 - x0, SIM_AERO_FIN_SPAN_EFF, x2 - x0,
                  0.5 * SIM_AERO_FIN_SPAN_EFF, th0 / SIM_DEG, th1 / SIM_DEG, th2 / SIM_DEG);
    assert_true(x0 > 0.0);
    assert_true(x1 > x0);
    assert_true(x1 - x0 < BLOW_SMALL_FRAC * x0);
    assert_rel(x2 - x0, 2.0 * (x1 - x0), BLOW_LINEAR_REL);
  }
}

/* One model: sim_derivative with the AVX2 body kernel against the scalar code at random
 * states (any attitude, |q| off 1, rates, body velocities that put the fins in attached,
 * stalled and reversed flow): derivatives, the force at O and the moment, bit for bit. */
static void kernel_matches_scalar(const char *what, const sim_system_def *def) {
  sim_model *m;
  sim_data *d;
  support_build(def, &m, &d);
  if (!sim_model_set_simd(m, 1)) {
    print_message("%s: no AVX2 on this CPU: the scalar body code only\n", what);
    support_release(m, d);
    return;
  }
  const int n = m->n_state;
  double *y = malloc(sizeof(double) * (size_t)n), *kv = malloc(sizeof(double) * (size_t)n),
         *ks = malloc(sizeof(double) * (size_t)n);
  double *fv = malloc(sizeof(double) * 3 * (size_t)m->n_nodes);
  double mv[3 * 4];
  assert_true(y && kv && ks && fv && m->n_rigid >= 1 && m->n_rigid <= 4);
  srand(15);
  for (int it = 0; it < 400; it++) {
    memcpy(y, d->y, sizeof(double) * (size_t)n);
    for (int i = 0; i < m->n_rigid; i++) {
      const sim_rigid *r = &m->rigids[i];
      double *q = y + r->y0, nq = 0.0;
      for (int j = 0; j < 4; j++) {
        q[j] = 2.0 * rand() / RAND_MAX - 1.0;
        nq += q[j] * q[j];
      }
      double sc = (0.95 + 0.1 * rand() / RAND_MAX) / sqrt(nq); /* |q| within 5% of 1 */
      for (int j = 0; j < 4; j++)
        q[j] *= sc;
      for (int j = 0; j < 3; j++) {
        q[4 + j] = (it % 4 ? 0.5 : 0.0) * (2.0 * rand() / RAND_MAX - 1.0);           /* rad/s */
        y[3 * m->n_free + 3 * r->node + j] = 15.0 * (2.0 * rand() / RAND_MAX - 1.0); /* m/s */
      }
      if (r->bal_on) { /* the ballonet air displaced (m), moving (m/s), past its end stop too */
        y[r->bal_y] = 1.5 * r->bal_slim * (2.0 * rand() / RAND_MAX - 1.0);
        y[r->bal_y + 1] = 2.0 * rand() / RAND_MAX - 1.0;
      }
    }
    if (it % 50 == 7) /* no motion relative to the air at all: the degenerate branches */
      for (int i = 0; i < m->n_rigid; i++) {
        const sim_rigid *r = &m->rigids[i];
        for (int j = 0; j < 3; j++)
          y[r->y0 + 4 + j] = y[3 * m->n_free + 3 * r->node + j] = 0.0;
      }
    sim_model_set_simd(m, 1);
    sim_derivative(m, d, 0.0, y, kv);
    memcpy(fv, d->force, sizeof(double) * 3 * (size_t)m->n_nodes);
    memcpy(mv, d->rigid_moment, sizeof(double) * 3 * (size_t)m->n_rigid);
    sim_model_set_simd(m, 0);
    sim_derivative(m, d, 0.0, y, ks);
    for (int j = 0; j < n; j++)
      if (memcmp(kv + j, ks + j, sizeof(double))) {
        print_message("%s state %d: dydt[%d] %.17g (AVX2) vs %.17g (scalar)\n", what, it, j, kv[j],
                      ks[j]);
        fail();
      }
    assert_memory_equal(fv, d->force, sizeof(double) * 3 * (size_t)m->n_nodes);
    assert_memory_equal(mv, d->rigid_moment, sizeof(double) * 3 * (size_t)m->n_rigid);
  }
  print_message("%s: 400 random states, AVX2 body kernel = scalar bit for bit\n", what);
  free(y);
  free(kv);
  free(ks);
  free(fv);
  support_release(m, d);
}

/* The AVX2 body kernel (m->simd) against the scalar code: the LAR streamlined body (hull and
 * three fins; five and eight fins), its coefficient table, and the examples with attachment
 * points, a harness drag, a lifting gas, four fins and a ballonet. */
static void test_avx2_kernel_bit_identical(void **state) {
  (void)state;
  sim_system_def def;
  tm_lar_streamlined(&def, 6.0);
  kernel_matches_scalar("LAR streamlined", &def);
  for (int nf = 5; nf <= SIM_AERO_MAX_FINS; nf += SIM_AERO_MAX_FINS - 5) { /* two fin groups */
    sim_rigid_def rd = *def.points[4].rigid;
    rd.aero.n_fins = nf;
    for (int i = 0; i < nf; i++) {
      rd.aero.fins[i] = rd.aero.fins[0];
      rd.aero.fins[i].dihedral_rad = (0.3 + 2.0 * i / nf) * SIM_PI;
      rd.aero.fins[i].area_m2 = 120.0 * 3 / nf;
    }
    const sim_rigid_def *keep = def.points[4].rigid;
    def.points[4].rigid = &rd;
    kernel_matches_scalar(nf == 5 ? "LAR streamlined, 5 fins" : "LAR streamlined, 8 fins", &def);
    def.points[4].rigid = keep;
  }
  tm_free(&def);
  static const char *const ex[] = {"lar-streamlined-table", "tcom365-harness",
                                   "drao-flight1",          "tcom365-break",
                                   "tcom365-thunderstorm",  "tcom365-ballonet"};
  for (size_t i = 0; i < sizeof ex / sizeof ex[0]; i++) {
    char path[96];
    snprintf(path, sizeof path, "api/examples/%s.json", ex[i]);
    cJSON *doc = support_load_json(path);
    api_scenario *sc = support_parse_doc(doc);
    kernel_matches_scalar(ex[i], &sc->system);
    api_scenario_free(sc);
    cJSON_Delete(doc);
  }
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_lamb_fineness_2_and_4),
      cmocka_unit_test(test_zero_incidence),
      cmocka_unit_test(test_coef_table_reproduces_estimate),
      cmocka_unit_test(test_coef_table_rates),
      cmocka_unit_test(test_sampled_rates_reproduce_estimate),
      cmocka_unit_test(test_symmetry_and_pitch_plane),
      cmocka_unit_test(test_free_body_conserves),
      cmocka_unit_test(test_hull_rotary_terms),
      cmocka_unit_test(test_lateral_stable_at_5_m_s),
      cmocka_unit_test(test_weathercock),
      cmocka_unit_test(test_pitch_decays),
      cmocka_unit_test(test_lar_streamlined_steady),
      cmocka_unit_test(test_wind_reversal_360),
      cmocka_unit_test(test_single_fin_matches_polar),
      cmocka_unit_test(test_induced_drag_blow_by),
      cmocka_unit_test(test_avx2_kernel_bit_identical),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
