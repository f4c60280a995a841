/* render/views.c - system, profile, track and attitude views (see views.h). */
#include "render/views.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "sim/consts.h"

/* ---- palette ---------------------------------------------------------------------- */
static const unsigned char C_TEXT[4] = {28, 32, 40, 255};
static const unsigned char C_TEXT2[4] = {78, 86, 98, 255};
static const unsigned char C_GROUND[4] = {226, 231, 219, 255};
static const unsigned char C_GRID[4] = {190, 199, 186, 255};
static const unsigned char C_GRID_AXIS[4] = {160, 170, 156, 255};
static const unsigned char C_CHART_GRID[4] = {222, 226, 232, 255};
static const unsigned char C_EARTH[4] = {233, 228, 216, 255};
static const unsigned char C_EARTH_LINE[4] = {120, 108, 86, 255};
static const unsigned char C_FRAME[4] = {110, 118, 130, 255};
static const unsigned char C_WINCH[4] = {74, 82, 96, 255};
static const unsigned char C_PAYLOAD[4] = {214, 150, 52, 255};
static const unsigned char C_HULL[4] = {212, 216, 226, 255};
static const unsigned char C_FIN[4] = {140, 152, 172, 255};
static const unsigned char C_WIND[4] = {30, 120, 190, 255};
static const unsigned char C_AX[3][4] = {
    {215, 40, 40, 255}, {30, 150, 60, 255}, {40, 80, 215, 255}};
static const unsigned char C_TRACE[4] = {60, 66, 76, 255};
static const unsigned char C_PANEL[4] = {255, 255, 255, 222};
static const unsigned char C_PANEL_EDGE[4] = {176, 184, 196, 255};
static const unsigned char C_WHITE[4] = {255, 255, 255, 255};

/* ---- helpers ---------------------------------------------------------------------- */
int render_aerostat_point(const sim_model *m) {
  for (int i = 0; i < m->n_points; i++)
    if (m->points[i].is_aerostat) return i;
  return -1;
}

void render_euler_matrix(const double e[3], double R[9]) {
  double cps = cos(e[0]), sps = sin(e[0]), cth = cos(e[1]), sth = sin(e[1]), cph = cos(e[2]),
         sph = sin(e[2]);
  /* Rz(psi) * Ry(-theta) * Rx(phi) */
  double Rz[9] = {cps, -sps, 0, sps, cps, 0, 0, 0, 1};
  double Ry[9] = {cth, 0, -sth, 0, 1, 0, sth, 0, cth};
  double Rx[9] = {1, 0, 0, 0, cph, -sph, 0, sph, cph};
  double T[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      T[3 * i + j] = 0.0;
      for (int k = 0; k < 3; k++)
        T[3 * i + j] += Rz[3 * i + k] * Ry[3 * k + j];
    }
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) {
      R[3 * i + j] = 0.0;
      for (int k = 0; k < 3; k++)
        R[3 * i + j] += T[3 * i + k] * Rx[3 * k + j];
    }
}

static void rot(const double R[9], const double v[3], double out[3]) {
  for (int i = 0; i < 3; i++)
    out[i] = R[3 * i] * v[0] + R[3 * i + 1] * v[1] + R[3 * i + 2] * v[2];
}

void render_wind_at_aerostat(const sim_model *m, const render_state *st, double wind[3]) {
  if (st->has_wind) {
    memcpy(wind, st->wind, sizeof(double) * 3);
    return;
  }
  int a = render_aerostat_point(m);
  double z = a >= 0 ? st->pos[3 * m->point_node[a] + 2] : m->wind.reference_height_m;
  double rho, u, nu;
  sim_model_air(m, z, &rho, &u, &nu);
  for (int k = 0; k < 3; k++)
    wind[k] = u * m->wind_dir[k];
}

void render_attitude(const sim_model *m, const render_state *st, const double wind[3],
                     double euler[3]) {
  if (st->has_attitude) {
    memcpy(euler, st->euler, sizeof(double) * 3);
    return;
  }
  double w[2] = {wind[0], wind[1]};
  if (st->has_velocity) {
    w[0] -= st->aerostat_vel[0];
    w[1] -= st->aerostat_vel[1];
  }
  double sp = hypot(w[0], w[1]);
  euler[0] = sp > 1e-6 ? atan2(-w[1], -w[0]) : atan2(-m->wind_dir[1], -m->wind_dir[0]);
  euler[1] = 0.0;
  euler[2] = 0.0;
}

void render_alpha_beta(const double R[9], const double wind[3], const double vel[3], double *alpha,
                       double *beta) {
  double v[3] = {vel[0] - wind[0], vel[1] - wind[1], vel[2] - wind[2]}, b[3];
  for (int i = 0; i < 3; i++)
    b[i] = R[i] * v[0] + R[3 + i] * v[1] + R[6 + i] * v[2]; /* R^T v */
  double sp = render_norm3(b);
  *alpha = (b[0] != 0.0 || b[2] != 0.0) ? atan2(-b[2], b[0]) : 0.0;
  *beta = sp > 0.0 ? asin(-b[1] / sp) : 0.0;
}

static double clampd(double x, double lo, double hi) {
  return x < lo ? lo : x > hi ? hi : x;
}

/* v without the sign of a rounded-away zero ("-0.0"): |v| below res becomes 0. */
static double nz(double v, double res) {
  return fabs(v) < 0.5 * res ? 0.0 : v;
}

static void fmt_tick(char *buf, size_t n, double v, double step) {
  int dec = step >= 1.0 ? 0 : (int)ceil(-log10(step) - 1e-9);
  if (dec > 6) dec = 6;
  if (fabs(v) < 0.5 * step * 1e-6) v = 0.0;
  snprintf(buf, n, "%.*f", dec, v);
}

/* Shading context: where the eye is. */
typedef struct shading {
  int ortho;
  double eye[3];  /* perspective */
  double back[3]; /* ortho: unit vector toward the viewer */
} shading;

static void view_dir(const shading *sh, const double p[3], double v[3]) {
  if (sh->ortho) {
    memcpy(v, sh->back, sizeof(double) * 3);
    return;
  }
  for (int k = 0; k < 3; k++)
    v[k] = sh->eye[k] - p[k];
  render_normalize3(v);
}

static void shaded_tri(render_scene *s, render_layer l, const shading *sh, const double p[3][3],
                       const double n[3][3], const unsigned char base[4]) {
  unsigned char c[3][4];
  double fn[3], e1[3], e2[3];
  for (int k = 0; k < 3; k++) {
    e1[k] = p[1][k] - p[0][k];
    e2[k] = p[2][k] - p[0][k];
  }
  render_cross3(e1, e2, fn);
  for (int i = 0; i < 3; i++) {
    double v[3], nn[3] = {n[i][0], n[i][1], n[i][2]};
    view_dir(sh, p[i], v);
    if (render_dot3(nn, v) < 0.0 && render_dot3(fn, v) * render_dot3(fn, nn) < 0.0)
      for (int k = 0; k < 3; k++)
        nn[k] = -nn[k]; /* two-sided flat parts (fins) */
    render_shade(base, nn, v, c[i]);
  }
  render_scene_tri(s, l, p[0], p[1], p[2], c[0], c[1], c[2]);
}

static void emit_sphere(render_scene *s, render_layer l, const shading *sh, const double c[3],
                        double r, const unsigned char base[4], int n_lon) {
  int n_lat = n_lon / 2;
  for (int j = 0; j < n_lat; j++) {
    double t0 = SIM_PI * j / n_lat, t1 = SIM_PI * (j + 1) / n_lat;
    for (int i = 0; i < n_lon; i++) {
      double f0 = 2.0 * SIM_PI * i / n_lon, f1 = 2.0 * SIM_PI * (i + 1) / n_lon;
      double n4[4][3] = {{sin(t0) * cos(f0), sin(t0) * sin(f0), cos(t0)},
                         {sin(t1) * cos(f0), sin(t1) * sin(f0), cos(t1)},
                         {sin(t1) * cos(f1), sin(t1) * sin(f1), cos(t1)},
                         {sin(t0) * cos(f1), sin(t0) * sin(f1), cos(t0)}};
      double p4[4][3];
      for (int q = 0; q < 4; q++)
        for (int k = 0; k < 3; k++)
          p4[q][k] = c[k] + r * n4[q][k];
      double pa[3][3], na[3][3];
      int A[2][3] = {{0, 1, 2}, {0, 2, 3}};
      for (int t = 0; t < 2; t++) {
        if ((j == 0 && t == 1) || (j == n_lat - 1 && t == 0)) continue; /* at the poles */
        for (int q = 0; q < 3; q++) {
          memcpy(pa[q], p4[A[t][q]], sizeof pa[q]);
          memcpy(na[q], n4[A[t][q]], sizeof na[q]);
        }
        shaded_tri(s, l, sh, pa, na, base);
      }
    }
  }
}

static void emit_box(render_scene *s, render_layer l, const shading *sh, const double c[3],
                     double hx, double hz, const unsigned char base[4]) {
  /* a box standing on c (c is its bottom centre) */
  static const int faces[6][4] = {{0, 1, 2, 3}, {4, 7, 6, 5}, {0, 4, 5, 1},
                                  {1, 5, 6, 2}, {2, 6, 7, 3}, {3, 7, 4, 0}};
  static const double fn[6][3] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0},
                                  {1, 0, 0},  {0, 1, 0}, {-1, 0, 0}};
  double v[8][3];
  for (int i = 0; i < 8; i++) {
    int sx = (i == 1 || i == 2 || i == 5 || i == 6) ? 1 : -1;
    int sy = (i == 2 || i == 3 || i == 6 || i == 7) ? 1 : -1;
    v[i][0] = c[0] + sx * hx;
    v[i][1] = c[1] + sy * hx;
    v[i][2] = c[2] + (i >= 4 ? 2.0 * hz : 0.0);
  }
  for (int f = 0; f < 6; f++) {
    double p[3][3], n[3][3];
    int tri[2][3] = {{0, 1, 2}, {0, 2, 3}};
    for (int t = 0; t < 2; t++) {
      for (int q = 0; q < 3; q++) {
        memcpy(p[q], v[faces[f][tri[t][q]]], sizeof p[q]);
        memcpy(n[q], fn[f], sizeof n[q]);
      }
      shaded_tri(s, l, sh, p, n, base);
    }
  }
}

/* Arrow from a to b: a shaft of width_px and a cone head of length hl and radius hr (m). */
static void emit_arrow(render_scene *s, render_layer l, const shading *sh, const double a[3],
                       const double b[3], double width_px, double hl, double hr,
                       const unsigned char col[4]) {
  double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
  double len = render_norm3(d);
  if (!(len > 0.0)) return;
  for (int k = 0; k < 3; k++)
    d[k] /= len;
  if (hl > 0.8 * len) {
    hr *= 0.8 * len / hl;
    hl = 0.8 * len;
  }
  double base[3] = {b[0] - hl * d[0], b[1] - hl * d[1], b[2] - hl * d[2]};
  render_scene_seg(s, l, a, base, col, width_px);
  double t[3] = {0, 0, 1}, e1[3], e2[3];
  if (fabs(d[2]) > 0.9) {
    t[0] = 1.0;
    t[2] = 0.0;
  }
  render_cross3(d, t, e1);
  render_normalize3(e1);
  render_cross3(d, e1, e2);
  int n = 14;
  for (int i = 0; i < n; i++) {
    double f0 = 2.0 * SIM_PI * i / n, f1 = 2.0 * SIM_PI * (i + 1) / n;
    double p[3][3], nn[3][3];
    for (int k = 0; k < 3; k++) {
      p[0][k] = base[k] + hr * (cos(f0) * e1[k] + sin(f0) * e2[k]);
      p[1][k] = base[k] + hr * (cos(f1) * e1[k] + sin(f1) * e2[k]);
      p[2][k] = b[k];
      double slope = hr / hl;
      nn[0][k] = cos(f0) * e1[k] + sin(f0) * e2[k] + slope * d[k];
      nn[1][k] = cos(f1) * e1[k] + sin(f1) * e2[k] + slope * d[k];
      nn[2][k] = 0.5 * (nn[0][k] + nn[1][k]);
    }
    for (int q = 0; q < 3; q++)
      render_normalize3(nn[q]);
    shaded_tri(s, l, sh, p, nn, col);
    double bc[3][3], bn[3][3];
    for (int k = 0; k < 3; k++) {
      bc[0][k] = p[1][k];
      bc[1][k] = p[0][k];
      bc[2][k] = base[k];
      bn[0][k] = bn[1][k] = bn[2][k] = -d[k];
    }
    shaded_tri(s, l, sh, bc, bn, col);
  }
}

static void emit_body(render_scene *s, render_layer l, const shading *sh, const render_mesh *me,
                      const double c[3], const double R[9]) {
  for (int t = 0; t < me->n_tri; t++) {
    double p[3][3], n[3][3];
    for (int q = 0; q < 3; q++) {
      int v = me->idx[3 * t + q];
      rot(R, me->pos + 3 * v, p[q]);
      for (int k = 0; k < 3; k++)
        p[q][k] += c[k];
      rot(R, me->nrm + 3 * v, n[q]);
    }
    int part = me->part[me->idx[3 * t]];
    shaded_tri(s, l, sh, p, n, part == RENDER_PART_FIN ? C_FIN : C_HULL);
  }
}

/* Circle outline in the overlay (pixels). */
static void ring2d(render_scene *s, double x, double y, double r, const unsigned char c[4],
                   double w) {
  int n = 28;
  for (int i = 0; i < n; i++) {
    double a0 = 2.0 * SIM_PI * i / n, a1 = 2.0 * SIM_PI * (i + 1) / n;
    render_scene_line2d(s, x + r * cos(a0), y + r * sin(a0), x + r * cos(a1), y + r * sin(a1), c,
                        w);
  }
}

/* 2-D arrow in the overlay from (x0,y0) to (x1,y1). */
static void arrow2d(render_scene *s, double x0, double y0, double x1, double y1, double w,
                    double head, const unsigned char c[4]) {
  double dx = x1 - x0, dy = y1 - y0, L = hypot(dx, dy);
  if (!(L > 0.0)) return;
  dx /= L;
  dy /= L;
  if (head > 0.6 * L) head = 0.6 * L;
  double bx = x1 - head * dx, by = y1 - head * dy;
  render_scene_line2d(s, x0, y0, bx + 0.3 * head * dx, by + 0.3 * head * dy, c, w);
  double a[3] = {x1, y1, 0}, b[3] = {bx - 0.45 * head * dy, by + 0.45 * head * dx, 0},
         cc[3] = {bx + 0.45 * head * dy, by - 0.45 * head * dx, 0};
  render_scene_tri(s, RENDER_LAYER_OVERLAY, a, b, cc, c, c, c);
}

/* ---- labels that avoid each other ------------------------------------------------- */
#define PLACER_MAX 512
typedef struct placer {
  int n;
  double r[PLACER_MAX][4];   /* x0 y0 x1 y1 */
  double bx0, by0, bx1, by1; /* allowed area */
} placer;

static int overlaps(const placer *pl, const double r[4]) {
  if (r[0] < pl->bx0 || r[1] < pl->by0 || r[2] > pl->bx1 || r[3] > pl->by1) return 1;
  for (int i = 0; i < pl->n; i++)
    if (r[0] < pl->r[i][2] && r[2] > pl->r[i][0] && r[1] < pl->r[i][3] && r[3] > pl->r[i][1])
      return 1;
  return 0;
}

static void placer_block(placer *pl, double x0, double y0, double x1, double y1) {
  if (pl->n < PLACER_MAX) {
    pl->r[pl->n][0] = x0;
    pl->r[pl->n][1] = y0;
    pl->r[pl->n][2] = x1;
    pl->r[pl->n][3] = y1;
    pl->n++;
  }
}

static double text_w(const render_input *in, const char *t, double size, int bold) {
  if (in->measure.width) return in->measure.width(in->measure.user, t, size, bold);
  return 0.58 * size * (double)strlen(t);
}

/* Places text near (x, y): prefer[] are candidate sides (0 right, 1 left, 2 above,
 * 3 below, 4 below-centred, 5 above-centred). required: place even if all collide
 * (clamped into the area). Returns 1 when placed. */
static int place_label(render_scene *s, placer *pl, const render_input *in, double x, double y,
                       double gap, double size, int bold, const unsigned char c[4], int required,
                       const int *prefer, int n_prefer, const char *text) {
  double w = text_w(in, text, size, bold), h = 1.2 * size;
  double best[4] = {0};
  int found = 0;
  for (int k = 0; k < n_prefer && !found; k++) {
    double r[4];
    switch (prefer[k]) {
    case 0:
      r[0] = x + gap;
      r[1] = y - 0.5 * h;
      break;
    case 1:
      r[0] = x - gap - w;
      r[1] = y - 0.5 * h;
      break;
    case 2:
      r[0] = x + 0.3 * gap;
      r[1] = y - gap - h;
      break;
    case 3:
      r[0] = x + 0.3 * gap;
      r[1] = y + gap;
      break;
    case 4:
      r[0] = x - 0.5 * w;
      r[1] = y + gap;
      break;
    default:
      r[0] = x - 0.5 * w;
      r[1] = y - gap - h;
      break;
    }
    r[2] = r[0] + w;
    r[3] = r[1] + h;
    if (k == 0) memcpy(best, r, sizeof best);
    if (!overlaps(pl, r)) {
      memcpy(best, r, sizeof best);
      found = 1;
    }
  }
  if (!found && !required) return 0;
  if (!found) { /* clamp the first choice into the area */
    double dx = 0, dy = 0;
    if (best[0] < pl->bx0) dx = pl->bx0 - best[0];
    if (best[2] > pl->bx1) dx = pl->bx1 - best[2];
    if (best[1] < pl->by0) dy = pl->by0 - best[1];
    if (best[3] > pl->by1) dy = pl->by1 - best[3];
    best[0] += dx;
    best[2] += dx;
    best[1] += dy;
    best[3] += dy;
  }
  placer_block(pl, best[0] - 2, best[1] - 1, best[2] + 2, best[3] + 1);
  render_scene_label(s, best[0], best[1] + 0.5 * h, size, RENDER_AX_LEFT, RENDER_AY_MIDDLE, bold, 1,
                     c, "%s", text);
  return 1;
}

/* ---- shared layout ---------------------------------------------------------------- */
typedef struct layout {
  double ui;
  double header_h, right_w, bottom_h;
  double f_title, f_sub, f_label, f_tick, f_small;
  double lw_tether;
} layout;

static layout make_layout(const render_scene *s, const render_opts *o) {
  layout L;
  double ui = fmin(s->width / 1280.0, s->height / 720.0);
  ui = clampd(ui, 0.55, 3.0);
  L.ui = ui;
  L.f_title = fmax(11.0, 21.0 * ui);
  L.f_sub = fmax(9.5, 14.0 * ui);
  L.f_label = fmax(9.5, 13.5 * ui);
  L.f_tick = fmax(9.0, 12.5 * ui);
  L.f_small = fmax(9.0, 12.0 * ui);
  L.header_h = (o->hide & RENDER_HIDE_OVERLAY) ? 6.0 * ui : L.f_title + L.f_sub + 30.0 * ui;
  L.right_w = (o->hide & (RENDER_HIDE_OVERLAY | RENDER_HIDE_TETHERS)) ? 6.0 * ui : 118.0 * ui;
  L.bottom_h = (o->hide & RENDER_HIDE_OVERLAY) ? 6.0 * ui : L.f_small + 18.0 * ui;
  L.lw_tether = fmax(1.5, 2.6 * ui);
  return L;
}

static void header(render_scene *s, const render_input *in, const layout *L, const char *dflt,
                   double aero_z, const double wind[3]) {
  const render_opts *o = in->o;
  if (o->hide & RENDER_HIDE_OVERLAY) return;
  double x = 16.0 * L->ui, y = 12.0 * L->ui;
  render_scene_label(s, x, y, L->f_title, RENDER_AX_LEFT, RENDER_AY_TOP, 1, 0, C_TEXT, "%s",
                     o->title ? o->title : dflt);
  double sp = hypot(wind[0], wind[1]);
  double dir = atan2(wind[1], wind[0]) / SIM_DEG;
  if (dir < 0) dir += 360.0;
  char line[512];
  if (aero_z > -1e29)
    snprintf(line, sizeof line,
             "t = %.2f s    wind %.1f m/s toward %.0f\xc2\xb0 at the aerostat (z = %.0f m)",
             in->st->t, sp, dir, aero_z);
  else
    snprintf(line, sizeof line, "t = %.2f s", in->st->t);
  render_scene_label(s, x, y + L->f_title + 8.0 * L->ui, L->f_sub, RENDER_AX_LEFT, RENDER_AY_TOP, 0,
                     0, C_TEXT2, "%s%s%s", line, o->subtitle ? "    " : "",
                     o->subtitle ? o->subtitle : "");
  render_scene_line2d(s, 0, L->header_h - 6.0 * L->ui, s->width, L->header_h - 6.0 * L->ui,
                      C_PANEL_EDGE, 1.0);
  if (o->footer && *o->footer) { /* provenance: top right, else bottom right */
    double tw = text_w(in, o->title ? o->title : dflt, L->f_title, 1);
    double fw = text_w(in, o->footer, L->f_small, 0);
    if (x + tw + 32.0 * L->ui + fw < s->width - x)
      render_scene_label(s, s->width - x, y + 0.5 * L->f_title, L->f_small, RENDER_AX_RIGHT,
                         RENDER_AY_MIDDLE, 0, 0, C_TEXT2, "%s", o->footer);
    else
      render_scene_label(s, s->width - x, s->height - 9.0 * L->ui, L->f_small, RENDER_AX_RIGHT,
                         RENDER_AY_BASELINE, 0, 0, C_TEXT2, "%s", o->footer);
  }
}

static void colorbar(render_scene *s, const render_input *in, const layout *L, double top,
                     double avail_h) {
  const render_opts *o = in->o;
  if (o->hide & (RENDER_HIDE_OVERLAY | RENDER_HIDE_TETHERS)) return;
  double ui = L->ui, tmax = s->tension_max_N;
  int kn = tmax >= 2000.0;
  double unit = kn ? 1000.0 : 1.0;
  double bw = 16.0 * ui, bh = fmin(avail_h - 80.0 * ui, 330.0 * ui);
  if (bh < 60.0 * ui) bh = 60.0 * ui;
  double x = s->width - L->right_w + 22.0 * ui, y = top + 34.0 * ui;
  render_scene_rect(s, x - 12.0 * ui, top, L->right_w - 16.0 * ui,
                    bh + 92.0 * ui + 1.2 * L->f_small, C_PANEL);
  render_scene_label(s, x - 4.0 * ui, top + 6.0 * ui, L->f_label, RENDER_AX_LEFT, RENDER_AY_TOP, 1,
                     0, C_TEXT, "Tension");
  render_scene_label(s, x - 4.0 * ui, top + 8.0 * ui + 1.2 * L->f_label, L->f_small, RENDER_AX_LEFT,
                     RENDER_AY_TOP, 0, 0, C_TEXT2, "(%s)", kn ? "kN" : "N");
  y += 1.2 * L->f_small;
  int n = 64;
  for (int i = 0; i < n; i++) {
    unsigned char c[4];
    render_colormap(1.0 - (i + 0.5) / n, c);
    render_scene_rect(s, x, y + bh * i / n, bw, bh / n + 0.5, c);
  }
  render_scene_line2d(s, x, y, x + bw, y, C_FRAME, 1.0);
  render_scene_line2d(s, x, y + bh, x + bw, y + bh, C_FRAME, 1.0);
  render_scene_line2d(s, x, y, x, y + bh, C_FRAME, 1.0);
  render_scene_line2d(s, x + bw, y, x + bw, y + bh, C_FRAME, 1.0);
  double step = render_nice_step(tmax / unit, 5);
  for (int k = 0;; k++) {
    double v = k * step;
    if (v > tmax / unit * (1.0 + 1e-9)) break;
    double yy = y + bh * (1.0 - v * unit / tmax);
    render_scene_line2d(s, x + bw, yy, x + bw + 5.0 * ui, yy, C_FRAME, 1.0);
    char b[32];
    fmt_tick(b, sizeof b, v, step);
    render_scene_label(s, x + bw + 8.0 * ui, yy, L->f_tick, RENDER_AX_LEFT, RENDER_AY_MIDDLE, 0, 0,
                       C_TEXT, "%s", b);
  }
  double sy = y + bh + 14.0 * ui;
  render_scene_rect(s, x, sy, bw, 4.0 * ui, render_slack_color);
  render_scene_label(s, x + bw + 8.0 * ui, sy + 2.0 * ui, L->f_small, RENDER_AX_LEFT,
                     RENDER_AY_MIDDLE, 0, 0, C_TEXT2, "slack");
}

static void legend(render_scene *s, const render_input *in, const layout *L, const char *text) {
  if (in->o->hide & RENDER_HIDE_OVERLAY) return;
  render_scene_label(s, 16.0 * L->ui, s->height - 9.0 * L->ui, L->f_small, RENDER_AX_LEFT,
                     RENDER_AY_BASELINE, 0, 0, C_TEXT2, "%s", text);
}

static void tension_scale(render_scene *s, const render_input *in) {
  double tmax = in->o->tension_max_N;
  if (!(tmax > 0.0)) {
    tmax = 0.0;
    for (int e = 0; e < in->m->n_elements; e++)
      if (in->tension[e] > tmax) tmax = in->tension[e];
    if (!(tmax > 0.0)) tmax = 1000.0;
    double unit = tmax >= 2000.0 ? 1000.0 : 1.0;
    double step = render_nice_step(tmax / unit, 5);
    tmax = ceil(tmax / unit / step - 1e-9) * step * unit;
  }
  s->tension_max_N = tmax;
}

static void tension_color(const render_scene *s, double t, unsigned char c[4]) {
  if (!(t > 0.0)) {
    memcpy(c, render_slack_color, 4);
    return;
  }
  render_colormap(t / s->tension_max_N, c);
}

static void draw_tethers(render_scene *s, const render_input *in, const double *pos,
                         const unsigned char *broken, render_layer layer, double width,
                         const unsigned char *flat) {
  if (in->o->hide & RENDER_HIDE_TETHERS) return;
  const sim_model *m = in->m;
  for (int e = 0; e < m->n_elements; e++) {
    if (broken && broken[e]) continue; /* a removed element: the line's parts fly free */
    const sim_element *el = &m->elements[e];
    unsigned char c[4];
    if (flat)
      memcpy(c, flat, 4);
    else
      tension_color(s, in->tension[e], c);
    render_scene_seg(s, layer, pos + 3 * el->a, pos + 3 * el->b, c, width);
  }
}

static void body_axes(render_scene *s, const render_input *in, const shading *sh, const double c[3],
                      const double R[9], const double len[3], double width, int labels, placer *pl,
                      const layout *L) {
  if (in->o->hide & RENDER_HIDE_AXES) return;
  double lmax = fmax(len[0], fmax(len[1], len[2]));
  for (int k = 0; k < 3; k++) {
    double e[3] = {R[k], R[3 + k], R[6 + k]}, tip[3];
    for (int j = 0; j < 3; j++)
      tip[j] = c[j] + len[k] * e[j];
    emit_arrow(s, RENDER_LAYER_WORLD, sh, c, tip, width, 0.11 * lmax, 0.035 * lmax, C_AX[k]);
    if (labels && !(in->o->hide & RENDER_HIDE_LABELS)) {
      double p0[2], p1[2];
      if (render_scene_project(s, c, p0, NULL) && render_scene_project(s, tip, p1, NULL)) {
        char t[8];
        snprintf(t, sizeof t, "%c_b", "xyz"[k]);
        double dx = p1[0] - p0[0], dy = p1[1] - p0[1], dl = hypot(dx, dy);
        if (dl < 12.0 * L->ui) continue; /* seen end-on: the label would sit on the body */
        double w = text_w(in, t, L->f_label, 1), h = 1.2 * L->f_label;
        double ux = dl > 1e-6 ? dx / dl : 1.0, uy = dl > 1e-6 ? dy / dl : 0.0;
        /* centre the label just beyond the tip, clear of it by half its box */
        double off = 6.0 * L->ui + 0.5 * fabs(ux) * w + 0.5 * fabs(uy) * h;
        double x = p1[0] + ux * off, y = p1[1] + uy * off;
        placer_block(pl, x - 0.5 * w, y - 0.5 * h, x + 0.5 * w, y + 0.5 * h);
        render_scene_label(s, x, y, L->f_label, RENDER_AX_CENTER, RENDER_AY_MIDDLE, 1, 1, C_AX[k],
                           "%s", t);
      }
    }
  }
}

/* Axis lengths that reach past the body: its extent along each body axis plus a margin. */
static void axes_lengths(const render_input *in, double scale_min, double len[3]) {
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  if (in->mesh) render_mesh_bounds(in->mesh, lo, hi);
  double cross = fmax(fmax(hi[1], -lo[1]), fmax(hi[2], -lo[2]));
  for (int k = 0; k < 3; k++)
    len[k] = fmax(hi[k] + 0.6 * cross, scale_min);
}

/* Body extent radius (m) of the mesh (largest distance from the origin). */
static double mesh_radius(const render_mesh *me) {
  double r = 0.0;
  if (!me) return 0.0;
  for (int i = 0; i < me->n_vert; i++)
    r = fmax(r, render_norm3(me->pos + 3 * i));
  return r;
}

/* Projected radius (pixels) of a ball of radius r (m) at p. */
static double proj_radius(const render_scene *s, const double p[3], double r) {
  double right[3] = {s->view[0], s->view[4], s->view[8]}, q[3], a[2], b[2];
  for (int k = 0; k < 3; k++)
    q[k] = p[k] + r * right[k];
  if (!render_scene_project(s, p, a, NULL) || !render_scene_project(s, q, b, NULL)) return 0.0;
  return hypot(b[0] - a[0], b[1] - a[1]);
}

/* Draws every point: winch boxes, payload spheres, the aerostat mesh. glyph: winch size (m). */
static void draw_points(render_scene *s, const render_input *in, const shading *sh,
                        const double *pos, double glyph, const double R[9], int rings,
                        const layout *L) {
  const sim_model *m = in->m;
  int ia = render_aerostat_point(m);
  for (int i = 0; i < m->n_points; i++) {
    const double *p = pos + 3 * m->point_node[i];
    const sim_point_def *pd = &m->points[i];
    double px[2];
    if (i == ia) {
      if (in->o->hide & RENDER_HIDE_BODY) continue;
      if (in->mesh) emit_body(s, RENDER_LAYER_WORLD, sh, in->mesh, p, R);
      continue;
    }
    if (pd->kind == SIM_POINT_FIXED) {
      emit_box(s, RENDER_LAYER_WORLD, sh, p, glyph, 0.6 * glyph, C_WINCH);
      continue;
    }
    double r = 0.5 * pd->diameter_m;
    if (r > 0.0) {
      emit_sphere(s, RENDER_LAYER_WORLD, sh, p, r, C_PAYLOAD, 16);
      if (rings && render_scene_project(s, p, px, NULL)) {
        double rp = proj_radius(s, p, r);
        if (rp < 4.0 * L->ui) {
          static const unsigned char ring[4] = {170, 110, 30, 255};
          ring2d(s, px[0], px[1], 5.0 * L->ui, ring, fmax(1.0, 1.4 * L->ui));
        }
      }
    }
  }
}

static void point_labels(render_scene *s, const render_input *in, const double *pos, placer *pl,
                         const layout *L) {
  if (in->o->hide & RENDER_HIDE_LABELS) return;
  const sim_model *m = in->m;
  int ia = render_aerostat_point(m);
  double apx[2] = {0, 0}, adepth = 0.0, arad = 0.0;
  if (ia >= 0 && in->mesh && !(in->o->hide & RENDER_HIDE_BODY)) {
    const double *q = pos + 3 * m->point_node[ia];
    if (render_scene_project(s, q, apx, &adepth)) arad = proj_radius(s, q, mesh_radius(in->mesh));
  }
  for (int i = 0; i < m->n_points; i++) {
    const double *p = pos + 3 * m->point_node[i];
    double px[2], depth;
    if (!render_scene_project(s, p, px, &depth)) continue;
    if (i != ia && arad > 0.0 && depth > adepth && hypot(px[0] - apx[0], px[1] - apx[1]) < arad)
      continue; /* hidden behind the aerostat */
    if (px[0] < s->vp[0] || px[0] > s->vp[0] + s->vp[2] || px[1] < s->vp[1] ||
        px[1] > s->vp[1] + s->vp[3])
      continue;
    const sim_point_def *pd = &m->points[i];
    double gap = 8.0 * L->ui;
    if (i == ia)
      gap += proj_radius(s, p, in->mesh ? mesh_radius(in->mesh) : 0.5 * pd->diameter_m);
    else if (pd->diameter_m > 0.0)
      gap += proj_radius(s, p, 0.5 * pd->diameter_m);
    if (pd->kind == SIM_POINT_FIXED) {
      static const int pref[5] = {4, 0, 1, 5, 3};
      place_label(s, pl, in, px[0], px[1], 9.0 * L->ui, L->f_label, 0, C_TEXT, 1, pref, 5,
                  pd->name);
    } else if (i == ia) {
      static const int pref[5] = {0, 2, 1, 3, 5};
      place_label(s, pl, in, px[0], px[1], gap, L->f_label, 1, C_TEXT, 1, pref, 5, pd->name);
    } else {
      static const int pref[5] = {0, 3, 1, 2, 4};
      place_label(s, pl, in, px[0], px[1], gap, L->f_label, 0, C_TEXT, 1, pref, 5, pd->name);
    }
  }
}

static void block_points(render_scene *s, const render_input *in, const double *pos, placer *pl,
                         double rad) {
  const sim_model *m = in->m;
  for (int i = 0; i < m->n_points; i++) {
    double px[2];
    if (render_scene_project(s, pos + 3 * m->point_node[i], px, NULL))
      placer_block(pl, px[0] - rad, px[1] - rad, px[0] + rad, px[1] + rad);
  }
}

/* Inertial X Y Z triad in the overlay at (x, y). */
static void triad(render_scene *s, const layout *L, double x, double y) {
  static const char *nm[3] = {"X", "Y", "Z"};
  double len = 30.0 * L->ui;
  for (int k = 0; k < 3; k++) {
    double dx = s->view[4 * k + 0], dy = -s->view[4 * k + 1];
    double l = hypot(dx, dy);
    if (l < 0.08) {
      render_scene_label(s, x + 6.0 * L->ui, y - 6.0 * L->ui, L->f_small, RENDER_AX_LEFT,
                         RENDER_AY_BASELINE, 1, 0, C_AX[k], "%s", nm[k]);
      continue;
    }
    arrow2d(s, x, y, x + len * dx, y + len * dy, fmax(1.0, 1.6 * L->ui), 7.0 * L->ui, C_AX[k]);
    render_scene_label(s, x + (len + 8.0 * L->ui) * dx / (l > 0.3 ? l : 0.3) * l,
                       y + (len + 8.0 * L->ui) * dy / (l > 0.3 ? l : 0.3) * l, L->f_small,
                       RENDER_AX_CENTER, RENDER_AY_MIDDLE, 1, 0, C_AX[k], "%s", nm[k]);
  }
}

/* Perspective fit: for a camera looking along -dir at target T with vertical half-angle
 * tangent ty and horizontal tx, the distance that puts every point inside; recentres T
 * on the points' projected box when asked. */
static double fit_points(const double *pts, int n, const double dir[3], const double r[3],
                         const double u[3], double tx, double ty, double T[3], int recentre) {
  double d = 0.0;
  for (int it = 0; it < (recentre ? 4 : 1); it++) {
    d = 0.0;
    for (int i = 0; i < n; i++) {
      double c[3] = {pts[3 * i] - T[0], pts[3 * i + 1] - T[1], pts[3 * i + 2] - T[2]};
      double x = render_dot3(c, r), y = render_dot3(c, u), z = render_dot3(c, dir);
      double need = fmax(z + fabs(x) / tx, z + fabs(y) / ty);
      if (need > d) d = need;
    }
    if (!recentre || it == 3) break;
    double x0 = 1e30, x1 = -1e30, y0 = 1e30, y1 = -1e30;
    for (int i = 0; i < n; i++) {
      double c[3] = {pts[3 * i] - T[0], pts[3 * i + 1] - T[1], pts[3 * i + 2] - T[2]};
      double x = render_dot3(c, r), y = render_dot3(c, u), z = render_dot3(c, dir);
      double depth = d - z;
      if (depth <= 1e-9) continue;
      double xn = x / (tx * depth), yn = y / (ty * depth);
      x0 = fmin(x0, xn);
      x1 = fmax(x1, xn);
      y0 = fmin(y0, yn);
      y1 = fmax(y1, yn);
    }
    double sx = 0.5 * (x0 + x1) * tx * d, sy = 0.5 * (y0 + y1) * ty * d;
    for (int k = 0; k < 3; k++)
      T[k] += sx * r[k] + sy * u[k];
  }
  return d;
}

/* Sets a perspective camera from opts over the given points of interest; fills sh. */
static void camera_fit(render_scene *s, const render_camera *cam, const double *pts, int n,
                       const double T0[3], int recentre, double *near_far_pts_extent, shading *sh) {
  double el = clampd(cam->elevation_rad, -85.0 * SIM_DEG, 89.5 * SIM_DEG);
  double az = cam->azimuth_rad;
  double dir[3] = {cos(el) * cos(az), cos(el) * sin(az), sin(el)};
  double f[3] = {-dir[0], -dir[1], -dir[2]}, up[3] = {0, 0, 1}, r[3], u[3];
  if (fabs(f[2]) > 0.9999) {
    up[1] = 1.0;
    up[2] = 0.0;
  }
  render_cross3(f, up, r);
  render_normalize3(r);
  render_cross3(r, f, u);
  double fov =
      cam->fov_rad > 0.0 ? clampd(cam->fov_rad, 5.0 * SIM_DEG, 120.0 * SIM_DEG) : 35.0 * SIM_DEG;
  double aspect = (double)s->vp[2] / (double)s->vp[3];
  double ty = tan(0.5 * fov) * 0.95, tx = ty * aspect * (0.95 / 0.95);
  double T[3];
  memcpy(T, cam->has_target ? cam->target : T0, sizeof T);
  double d = cam->distance_m > 0.0
                 ? cam->distance_m
                 : fit_points(pts, n, dir, r, u, tx, ty, T, recentre && !cam->has_target);
  if (!(d > 0.0)) d = 10.0;
  double eye[3] = {T[0] + d * dir[0], T[1] + d * dir[1], T[2] + d * dir[2]};
  double zmin = 1e30, zmax = 0.0;
  for (int i = 0; i < n; i++) {
    double c[3] = {pts[3 * i] - eye[0], pts[3 * i + 1] - eye[1], pts[3 * i + 2] - eye[2]};
    double depth = -render_dot3(c, dir);
    zmin = fmin(zmin, depth);
    zmax = fmax(zmax, depth);
  }
  double ext = near_far_pts_extent ? *near_far_pts_extent : 0.0;
  double znear = fmax(0.6 * zmin, 1e-3 * (zmax + ext));
  double zfar = 1.3 * zmax + ext + 1.0;
  if (znear <= 0.0 || !(zmin < 1e29)) znear = 0.01 * d;
  render_scene_look_at(s, eye, T, fov, znear, zfar);
  sh->ortho = 0;
  memcpy(sh->eye, eye, sizeof eye);
}

/* Points of interest, gathered into a small buffer plus the node array. */
#define POI_MAX 2048
typedef struct poi {
  int n;
  double p[POI_MAX * 3];
} poi;

static void poi_add(poi *q, double x, double y, double z) {
  if (q->n < POI_MAX) {
    q->p[3 * q->n] = x;
    q->p[3 * q->n + 1] = y;
    q->p[3 * q->n + 2] = z;
    q->n++;
  }
}

static void poi_ball(poi *q, const double c[3], double r) {
  for (int k = 0; k < 3; k++) {
    double a[3] = {c[0], c[1], c[2]}, b[3] = {c[0], c[1], c[2]};
    a[k] -= r;
    b[k] += r;
    poi_add(q, a[0], a[1], a[2]);
    poi_add(q, b[0], b[1], b[2]);
  }
  double h = r * 0.7071;
  for (int i = 0; i < 4; i++)
    poi_add(q, c[0] + ((i & 1) ? h : -h), c[1] + ((i & 2) ? h : -h), c[2]);
}

/* Nodes subsampled into q (at most max_nodes of them, all when fewer). */
static void poi_nodes(poi *q, const double *pos, int n_nodes, int max_nodes) {
  int stride = n_nodes > max_nodes ? (n_nodes + max_nodes - 1) / max_nodes : 1;
  for (int i = 0; i < n_nodes; i += stride)
    poi_add(q, pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]);
  if (n_nodes > 0 && (n_nodes - 1) % stride)
    poi_add(q, pos[3 * (n_nodes - 1)], pos[3 * (n_nodes - 1) + 1], pos[3 * (n_nodes - 1) + 2]);
}

/* ---- system view ------------------------------------------------------------------ */

/* ---- insets: small things made visible ------------------------------------------- */

/* A metric length for a scale bar of about target (m), and its label. */
static double scale_bar_length(double target, char *label, size_t n) {
  double len = render_nice_step(target, 1);
  if (len >= 1.0)
    snprintf(label, n, "%g m", len);
  else if (len >= 0.01)
    snprintf(label, n, "%g cm", len * 100.0);
  else if (len >= 1e-3)
    snprintf(label, n, "%g mm", len * 1e3);
  else
    snprintf(label, n, "%g \xc2\xb5m", len * 1e6);
  return len;
}

/* Panel of an inset (pixels) with a title above its top edge. */
static void inset_panel(render_scene *s, const layout *L, double x, double y, double w, double h,
                        const char *title) {
  double lw = fmax(1.0, L->ui);
  render_scene_rect(s, x, y, w, h, C_PANEL);
  render_scene_line2d(s, x, y, x + w, y, C_PANEL_EDGE, lw);
  render_scene_line2d(s, x, y + h, x + w, y + h, C_PANEL_EDGE, lw);
  render_scene_line2d(s, x, y, x, y + h, C_PANEL_EDGE, lw);
  render_scene_line2d(s, x + w, y, x + w, y + h, C_PANEL_EDGE, lw);
  render_scene_label(s, x + 6.0 * L->ui, y + 5.0 * L->ui, L->f_small, RENDER_AX_LEFT, RENDER_AY_TOP,
                     1, 0, C_TEXT, "%s", title);
}

/* A scale bar of len_px pixels at (x, y) (its left end), labelled. */
static void scale_bar(render_scene *s, const layout *L, double x, double y, double len_px,
                      const char *label) {
  double lw = fmax(1.2, 1.6 * L->ui), tk = 4.0 * L->ui;
  render_scene_line2d(s, x, y, x + len_px, y, C_TEXT, lw);
  render_scene_line2d(s, x, y - tk, x, y + tk, C_TEXT, lw);
  render_scene_line2d(s, x + len_px, y - tk, x + len_px, y + tk, C_TEXT, lw);
  render_scene_label(s, x + len_px + 5.0 * L->ui, y, L->f_small, RENDER_AX_LEFT, RENDER_AY_MIDDLE,
                     0, 0, C_TEXT2, "%s", label);
}

/* The aerostat's body at its attitude, seen along the main camera (orthographic), in an
 * inset of side px at (x, y): for a body too small to see in the system view. Painter's
 * order without a sort: fins behind the hull's centre, the hull's front faces, the other
 * fins. Body axes x y z as arrows. */
static void body_inset(render_scene *s, const render_input *in, const layout *L, const double R[9],
                       double x, double y, double side) {
  const render_mesh *me = in->mesh;
  if (!me || me->n_tri == 0) return;
  double right[3] = {s->view[0], s->view[4], s->view[8]};
  double up[3] = {s->view[1], s->view[5], s->view[9]};
  double back[3] = {s->view[2], s->view[6], s->view[10]};
  double len[3];
  axes_lengths(in, 0.0, len);
  double ext = 0.0;
  for (int i = 0; i < me->n_vert; i++) {
    double w[3];
    rot(R, me->pos + 3 * i, w);
    ext = fmax(ext, fmax(fabs(render_dot3(w, right)), fabs(render_dot3(w, up))));
  }
  for (int k = 0; k < 3; k++) {
    double e[3] = {R[k] * len[k], R[3 + k] * len[k], R[6 + k] * len[k]};
    ext = fmax(ext, fmax(fabs(render_dot3(e, right)), fabs(render_dot3(e, up))));
  }
  if (!(ext > 0.0)) return;
  double title_h = 1.6 * L->f_small + 6.0 * L->ui;
  inset_panel(s, L, x, y, side, side + title_h, "Aerostat at its attitude");
  double cx = x + 0.5 * side, cy = y + title_h + 0.5 * side;
  double k = 0.40 * side / ext; /* pixels per metre */
  for (int pass = 0; pass < 3; pass++)
    for (int t = 0; t < me->n_tri; t++) {
      int part = me->part[me->idx[3 * t]];
      double p[3][3], n[3][3], cz = 0.0, nz_ = 0.0;
      for (int q = 0; q < 3; q++) {
        int v = me->idx[3 * t + q];
        rot(R, me->pos + 3 * v, p[q]);
        rot(R, me->nrm + 3 * v, n[q]);
        cz += render_dot3(p[q], back);
        nz_ += render_dot3(n[q], back);
      }
      int fin = part == RENDER_PART_FIN;
      if (pass == 0 && !(fin && cz < 0.0)) continue;
      if (pass == 1 && (fin || nz_ <= 0.0)) continue;
      if (pass == 2 && !(fin && cz >= 0.0)) continue;
      double a[3][3];
      unsigned char c[3][4];
      for (int q = 0; q < 3; q++) {
        if (render_dot3(n[q], back) < 0.0 && fin)
          for (int j = 0; j < 3; j++)
            n[q][j] = -n[q][j];
        render_shade(fin ? C_FIN : C_HULL, n[q], back, c[q]);
        a[q][0] = cx + k * render_dot3(p[q], right);
        a[q][1] = cy - k * render_dot3(p[q], up);
        a[q][2] = 0.0;
      }
      render_scene_tri(s, RENDER_LAYER_OVERLAY, a[0], a[1], a[2], c[0], c[1], c[2]);
    }
  if (!(in->o->hide & RENDER_HIDE_AXES))
    for (int j = 0; j < 3; j++) {
      double e[3] = {R[j] * len[j], R[3 + j] * len[j], R[6 + j] * len[j]};
      arrow2d(s, cx, cy, cx + k * render_dot3(e, right), cy - k * render_dot3(e, up),
              fmax(1.2, 1.8 * L->ui), 8.0 * L->ui, C_AX[j]);
    }
  char lab[32];
  double bl = scale_bar_length(0.3 * side / k, lab, sizeof lab);
  scale_bar(s, L, x + 10.0 * L->ui, y + title_h + side - 12.0 * L->ui, bl * k, lab);
}

/* The aerostat's trace zoomed into an inset of side px at (x, y), with its own scale bar,
 * coloured by time (start: open ring, now: dot): for motion small beside the body. */
static void trace_inset(render_scene *s, const render_input *in, const layout *L, double x,
                        double y, double side, double main_m_per_px) {
  const render_trace *tr = &in->st->trace;
  double lo0 = 1e300, hi0 = -1e300, lo1 = 1e300, hi1 = -1e300;
  for (int i = 0; i < tr->n; i++) {
    lo0 = fmin(lo0, tr->pos[3 * i]);
    hi0 = fmax(hi0, tr->pos[3 * i]);
    lo1 = fmin(lo1, tr->pos[3 * i + 1]);
    hi1 = fmax(hi1, tr->pos[3 * i + 1]);
  }
  double ext = fmax(hi0 - lo0, hi1 - lo1);
  double title_h = 1.6 * L->f_small + 6.0 * L->ui;
  double pad = 16.0 * L->ui;
  if (!(ext > 1e-6)) {
    inset_panel(s, L, x, y, side, title_h + 2.2 * L->f_small, "Trace: no motion");
    render_scene_label(s, x + 6.0 * L->ui, y + title_h + 2.0 * L->ui, L->f_small, RENDER_AX_LEFT,
                       RENDER_AY_TOP, 0, 0, C_TEXT2, "the aerostat moved < 1 \xc2\xb5m");
    return;
  }
  double k = (side - 2.0 * pad) / ext; /* pixels per metre */
  double t0 = tr->t ? tr->t[0] : 0.0, t1 = tr->t ? tr->t[tr->n - 1] : 1.0;
  char title[96];
  snprintf(title, sizeof title, "Trace, zoomed \xc3\x97%.3g, %.4g-%.4g s", main_m_per_px * k, t0,
           t1);
  inset_panel(s, L, x, y, side, side + title_h, title);
  double cx = x + 0.5 * side, cy = y + title_h + 0.5 * side;
  double mx = 0.5 * (lo0 + hi0), my = 0.5 * (lo1 + hi1);
  for (int i = 1; i < tr->n; i++) {
    unsigned char c[4];
    render_colormap(tr->t && t1 > t0 ? (tr->t[i] - t0) / (t1 - t0) : (double)i / tr->n, c);
    render_scene_line2d(s, cx + k * (tr->pos[3 * i - 3] - mx), cy - k * (tr->pos[3 * i - 2] - my),
                        cx + k * (tr->pos[3 * i] - mx), cy - k * (tr->pos[3 * i + 1] - my), c,
                        fmax(1.0, 1.4 * L->ui));
  }
  ring2d(s, cx + k * (tr->pos[0] - mx), cy - k * (tr->pos[1] - my), 4.0 * L->ui, C_TEXT2,
         fmax(1.0, 1.2 * L->ui));
  const double *q = tr->pos + 3 * (tr->n - 1);
  double d = 5.0 * L->ui;
  render_scene_rect(s, cx + k * (q[0] - mx) - 0.5 * d, cy - k * (q[1] - my) - 0.5 * d, d, d,
                    C_TEXT);
  char lab[32];
  double bl = scale_bar_length(0.3 * ext, lab, sizeof lab);
  scale_bar(s, L, x + 10.0 * L->ui, y + title_h + side - 10.0 * L->ui, bl * k, lab);
  render_scene_label(s, x + side - 6.0 * L->ui, y + title_h + side - 10.0 * L->ui, L->f_small,
                     RENDER_AX_RIGHT, RENDER_AY_MIDDLE, 0, 0, C_TEXT2, "x right, y up");
}

static void chart_margins(render_scene *s, const layout *L, const render_opts *o);

/* What the views of the world start from: the layout, the viewport (a chart's margins,
 * or the 3D view right of a left panel of panel_w_ui UI units, 0 = none), the tension
 * colour scale, the aerostat point (-1 = none) and its attitude in the wind at it. */
typedef struct view_base {
  layout L;
  double panel_w;               /* left panel (px), 0 = none */
  int ia;                       /* the aerostat point, -1 = none */
  double wind[3], eul[3], R[9]; /* wind at the aerostat (m/s), its attitude, rotation */
} view_base;

enum { VIEW_CHART = -1 };

static void view_begin(render_scene *s, const render_input *in, double panel_w_ui, view_base *v) {
  const render_opts *o = in->o;
  v->L = make_layout(s, o);
  const layout *L = &v->L;
  s->ui = L->ui;
  v->panel_w = 0.0;
  if (panel_w_ui == VIEW_CHART) {
    chart_margins(s, L, o);
  } else {
    v->panel_w = (o->hide & RENDER_HIDE_OVERLAY) ? 0.0 : panel_w_ui * L->ui;
    s->vp[0] = (int)lrint(v->panel_w + 8.0 * L->ui);
    s->vp[1] = (int)lrint(L->header_h);
    s->vp[2] = (int)lrint(s->width - v->panel_w - L->right_w - 16.0 * L->ui);
    s->vp[3] = (int)lrint(s->height - L->header_h - L->bottom_h);
  }
  tension_scale(s, in);
  v->ia = render_aerostat_point(in->m);
  render_wind_at_aerostat(in->m, in->st, v->wind);
  render_attitude(in->m, in->st, v->wind, v->eul);
  render_euler_matrix(v->eul, v->R);
}

static int view_system(render_scene *s, const render_input *in, char *err, size_t errlen) {
  (void)err;
  (void)errlen;
  const sim_model *m = in->m;
  const render_state *st = in->st;
  const render_opts *o = in->o;
  const double *pos = st->pos;
  view_base v;
  view_begin(s, in, 0.0, &v);
  const layout L = v.L;
  const int ia = v.ia;
  const double *wind = v.wind, *R = v.R;
  const double *pa = ia >= 0 ? pos + 3 * m->point_node[ia] : NULL;
  double brad = mesh_radius(in->mesh);

  /* the ground grid: the footprint of everything, at least half the height across */
  double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
  for (int i = 0; i < m->n_nodes; i++)
    for (int k = 0; k < 3; k++) {
      lo[k] = fmin(lo[k], pos[3 * i + k]);
      hi[k] = fmax(hi[k], pos[3 * i + k]);
    }
  double span = fmax(hi[0] - lo[0], hi[1] - lo[1]);
  double height = fmax(hi[2], 0.0);
  span = fmax(span, 0.6 * height);
  span = fmax(span, 4.0 * brad);
  if (!(span > 0.0)) span = 10.0;
  double step = render_nice_step(span * 1.15, 8);
  double cx = 0.5 * (lo[0] + hi[0]), cy = 0.5 * (lo[1] + hi[1]);
  double half = 0.5 * span * 1.15;
  double gx0 = floor((cx - half) / step) * step, gx1 = ceil((cx + half) / step) * step;
  double gy0 = floor((cy - half) / step) * step, gy1 = ceil((cy + half) / step) * step;
  double gz = fmin(lo[2], 0.0);
  double glyph = 0.008 * fmax(gx1 - gx0, gy1 - gy0);

  /* wind arrow: upwind edge of the grid, at the aerostat height */
  double wd[3] = {m->wind_dir[0], m->wind_dir[1], 0.0};
  double wsp = hypot(wind[0], wind[1]);
  if (wsp > 1e-9) {
    wd[0] = wind[0] / wsp;
    wd[1] = wind[1] / wsp;
  }
  double az = pa ? pa[2] : 0.5 * height;
  double wl = 0.22 * fmax(gx1 - gx0, gy1 - gy0);
  double wc[3] = {0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), az};
  double reach = 0.5 * fmin(gx1 - gx0, gy1 - gy0);
  double w0[3] = {wc[0] - wd[0] * reach, wc[1] - wd[1] * reach, az};
  double w1[3] = {w0[0] + wd[0] * wl, w0[1] + wd[1] * wl, az};
  int show_wind = !(o->hide & RENDER_HIDE_WIND);

  poi P;
  P.n = 0;
  poi_nodes(&P, pos, m->n_nodes, POI_MAX - 64);
  /* the ground below every node (the grid itself may run out of the frame) */
  for (int i = 0; i<m->n_nodes; i += m->n_nodes> 500 ? m->n_nodes / 500 : 1)
    poi_add(&P, pos[3 * i], pos[3 * i + 1], gz);
  for (int i = 0; i < m->n_points; i++)
    if (m->points[i].kind == SIM_POINT_FIXED) {
      const double *q = pos + 3 * m->point_node[i];
      poi_ball(&P, q, 2.0 * glyph);
    }
  if (pa) poi_ball(&P, pa, fmax(brad, 1.2 * brad));
  if (show_wind) {
    poi_add(&P, w0[0], w0[1], w0[2]);
    poi_add(&P, w1[0], w1[1], w1[2]);
  }
  double T0[3] = {0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), 0.5 * (gz + hi[2])};
  shading sh;
  double ext = span;
  camera_fit(s, &o->camera, P.p, P.n, T0, 1, &ext, &sh);
  int content[4];
  memcpy(content, s->vp, sizeof content);
  int full[4] = {0, (int)lrint(L.header_h - 6.0 * L.ui), s->width,
                 s->height - (int)lrint(L.header_h - 6.0 * L.ui)};
  render_scene_widen(s, full);

  /* ground and grid */
  if (!(o->hide & RENDER_HIDE_GROUND)) {
    double a[3] = {gx0, gy0, gz}, b[3] = {gx1, gy0, gz}, c[3] = {gx1, gy1, gz},
           d[3] = {gx0, gy1, gz};
    render_scene_tri(s, RENDER_LAYER_UNDER, a, b, c, C_GROUND, C_GROUND, C_GROUND);
    render_scene_tri(s, RENDER_LAYER_UNDER, a, c, d, C_GROUND, C_GROUND, C_GROUND);
    double lw = fmax(1.0, 1.0 * L.ui);
    for (double x = gx0; x <= gx1 + 1e-6 * step; x += step) {
      double p0[3] = {x, gy0, gz}, p1[3] = {x, gy1, gz};
      render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, fabs(x) < 1e-6 * step ? C_GRID_AXIS : C_GRID,
                       lw);
    }
    for (double y = gy0; y <= gy1 + 1e-6 * step; y += step) {
      double p0[3] = {gx0, y, gz}, p1[3] = {gx1, y, gz};
      render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, fabs(y) < 1e-6 * step ? C_GRID_AXIS : C_GRID,
                       lw);
    }
  }
  draw_tethers(s, in, pos, st->elem_broken, RENDER_LAYER_WORLD, L.lw_tether, NULL);
  draw_points(s, in, &sh, pos, glyph, R, 1, &L);
  placer pl = {.bx0 = content[0],
               .by0 = content[1],
               .bx1 = content[0] + content[2],
               .by1 = content[1] + content[3]};
  block_points(s, in, pos, &pl, 5.0 * L.ui);
  int axes_drawn = 0;
  if (pa) {
    double px[2];
    if (!(o->hide & RENDER_HIDE_BODY) && render_scene_project(s, pa, px, NULL)) {
      double q2[3] = {pa[0], pa[1], pa[2] + brad}, px2[2];
      render_scene_project(s, q2, px2, NULL);
      double rp = hypot(px2[0] - px[0], px2[1] - px[1]);
      if (rp < 6.0 * L.ui) ring2d(s, px[0], px[1], 7.0 * L.ui, C_FRAME, fmax(1.0, 1.4 * L.ui));
    }
    if (proj_radius(s, pa, brad) >= 10.0 * L.ui) {
      axes_drawn = !(o->hide & RENDER_HIDE_AXES);
      double len[3];
      axes_lengths(in, 0.0, len);
      body_axes(s, in, &sh, pa, R, len, fmax(1.2, 1.8 * L.ui), 1, &pl, &L);
    }
  }
  if (show_wind) {
    emit_arrow(s, RENDER_LAYER_WORLD, &sh, w0, w1, fmax(2.0, 3.5 * L.ui), 0.22 * wl, 0.06 * wl,
               C_WIND);
    double px[2];
    if (render_scene_project(s, w0, px, NULL) && !(o->hide & RENDER_HIDE_LABELS)) {
      static const int pref[4] = {5, 4, 1, 0};
      char t[64];
      snprintf(t, sizeof t, "wind %.1f m/s", wsp);
      place_label(s, &pl, in, px[0], px[1], 8.0 * L.ui, L.f_label, 1, C_WIND, 1, pref, 4, t);
    }
  }
  point_labels(s, in, pos, &pl, &L);
  /* a body too small to see: an inset of it at its attitude, top right of the content */
  if (pa && in->mesh && !(o->hide & (RENDER_HIDE_BODY | RENDER_HIDE_OVERLAY)) &&
      proj_radius(s, pa, brad) < 10.0 * L.ui) {
    double side = fmin(0.30 * content[3], 0.22 * content[2]);
    double ix = content[0] + content[2] - side - 12.0 * L.ui, iy = content[1] + 12.0 * L.ui;
    double px[2];
    if (render_scene_project(s, pa, px, NULL)) /* a leader from the inset to the body */
      render_scene_line2d(s, ix, iy + 0.5 * side, px[0], px[1], C_PANEL_EDGE, fmax(1.0, L.ui));
    body_inset(s, in, &L, R, ix, iy, side);
  }

  char title[RENDER_LABEL_MAX];
  snprintf(title, sizeof title, "System view");
  header(s, in, &L, title, pa ? pa[2] : -1e30, wind);
  colorbar(s, in, &L, L.header_h, content[3]);
  if (!(o->hide & RENDER_HIDE_OVERLAY)) {
    triad(s, &L, content[0] + 50.0 * L.ui, content[1] + content[3] - 50.0 * L.ui);
    char leg[512];
    double sd = step >= 1000.0 ? step / 1000.0 : step;
    snprintf(leg, sizeof leg,
             "Ground grid: %g %s squares    %sCamera: az %.0f\xc2\xb0, el %.0f\xc2\xb0", sd,
             step >= 1000.0 ? "km" : "m", axes_drawn ? "Body axes: x red, y green, z blue    " : "",
             o->camera.azimuth_rad / SIM_DEG, o->camera.elevation_rad / SIM_DEG);
    legend(s, in, &L, leg);
  }
  return 0;
}

/* ---- chart frame for the orthographic views ---------------------------------------- */
typedef struct chart {
  double x0, x1, y0, y1; /* world range along the screen axes (m) */
  double ar[3], au[3];   /* world axes of screen right and up */
  double step;           /* grid step (m) */
} chart;

/* Fits [lo, hi] (screen axes) into the viewport with equal scales and margins. */
static void chart_fit(render_scene *s, chart *c, double lo0, double hi0, double lo1, double hi1,
                      double margin) {
  double w = hi0 - lo0, h = hi1 - lo1;
  if (!(w > 0.0)) w = 1.0;
  if (!(h > 0.0)) h = 1.0;
  double k = fmax(w / s->vp[2], h / s->vp[3]) * (1.0 + 2.0 * margin);
  double cx = 0.5 * (lo0 + hi0), cy = 0.5 * (lo1 + hi1);
  c->x0 = cx - 0.5 * k * s->vp[2];
  c->x1 = cx + 0.5 * k * s->vp[2];
  c->y0 = cy - 0.5 * k * s->vp[3];
  c->y1 = cy + 0.5 * k * s->vp[3];
  s->world_per_px = k;
  c->step = render_nice_step(fmax(c->x1 - c->x0, c->y1 - c->y0), 9);
  double px_per_step = c->step / k;
  if (px_per_step < 55.0 * s->ui) c->step *= px_per_step < 27.0 * s->ui ? 5.0 : 2.0;
}

static void chart_point(const chart *c, double a, double b, double depth, const double back[3],
                        double p[3]) {
  for (int k = 0; k < 3; k++)
    p[k] = a * c->ar[k] + b * c->au[k] + depth * back[k];
}

static void chart_grid(render_scene *s, const chart *c, const layout *L, const char *xlabel,
                       const char *ylabel, int hide_overlay) {
  double back[3];
  render_cross3(c->ar, c->au, back);
  double lw = fmax(1.0, L->ui);
  double st = c->step;
  double q[4][3];
  chart_point(c, c->x0, c->y0, 0, back, q[0]);
  chart_point(c, c->x1, c->y0, 0, back, q[1]);
  chart_point(c, c->x1, c->y1, 0, back, q[2]);
  chart_point(c, c->x0, c->y1, 0, back, q[3]);
  render_scene_tri(s, RENDER_LAYER_UNDER, q[0], q[1], q[2], C_WHITE, C_WHITE, C_WHITE);
  render_scene_tri(s, RENDER_LAYER_UNDER, q[0], q[2], q[3], C_WHITE, C_WHITE, C_WHITE);
  for (double a = ceil(c->x0 / st) * st; a <= c->x1; a += st) {
    double p0[3], p1[3];
    chart_point(c, a, c->y0, 0, back, p0);
    chart_point(c, a, c->y1, 0, back, p1);
    render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, C_CHART_GRID, lw);
  }
  for (double b = ceil(c->y0 / st) * st; b <= c->y1; b += st) {
    double p0[3], p1[3];
    chart_point(c, c->x0, b, 0, back, p0);
    chart_point(c, c->x1, b, 0, back, p1);
    render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, C_CHART_GRID, lw);
  }
  if (hide_overlay) return;
  double X0 = s->vp[0], Y0 = s->vp[1], X1 = s->vp[0] + s->vp[2], Y1 = s->vp[1] + s->vp[3];
  render_scene_line2d(s, X0, Y0, X1, Y0, C_FRAME, lw);
  render_scene_line2d(s, X0, Y1, X1, Y1, C_FRAME, lw);
  render_scene_line2d(s, X0, Y0, X0, Y1, C_FRAME, lw);
  render_scene_line2d(s, X1, Y0, X1, Y1, C_FRAME, lw);
  double tk = 5.0 * L->ui;
  for (double a = ceil(c->x0 / st) * st; a <= c->x1; a += st) {
    double x = X0 + (a - c->x0) / (c->x1 - c->x0) * s->vp[2];
    render_scene_line2d(s, x, Y1, x, Y1 + tk, C_FRAME, lw);
    char b[32];
    fmt_tick(b, sizeof b, a, st);
    render_scene_label(s, x, Y1 + tk + 2.0 * L->ui, L->f_tick, RENDER_AX_CENTER, RENDER_AY_TOP, 0,
                       0, C_TEXT, "%s", b);
  }
  for (double bb = ceil(c->y0 / st) * st; bb <= c->y1; bb += st) {
    double y = Y1 - (bb - c->y0) / (c->y1 - c->y0) * s->vp[3];
    render_scene_line2d(s, X0 - tk, y, X0, y, C_FRAME, lw);
    char b[32];
    fmt_tick(b, sizeof b, bb, st);
    render_scene_label(s, X0 - tk - 3.0 * L->ui, y, L->f_tick, RENDER_AX_RIGHT, RENDER_AY_MIDDLE, 0,
                       0, C_TEXT, "%s", b);
  }
  render_scene_label(s, 0.5 * (X0 + X1), Y1 + tk + 4.0 * L->ui + 1.25 * L->f_tick, L->f_label,
                     RENDER_AX_CENTER, RENDER_AY_TOP, 0, 0, C_TEXT2, "%s", xlabel);
  /* the vertical axis title sits above the tick labels, left-aligned with them */
  render_scene_label(s, X0 - tk - 3.0 * L->ui, Y0 - 6.0 * L->ui, L->f_label, RENDER_AX_LEFT,
                     RENDER_AY_BASELINE, 0, 0, C_TEXT2, "%s", ylabel);
}

static void chart_margins(render_scene *s, const layout *L, const render_opts *o) {
  double left = (o->hide & RENDER_HIDE_OVERLAY) ? 6.0 * L->ui : 74.0 * L->ui;
  double bottom = (o->hide & RENDER_HIDE_OVERLAY) ? 6.0 * L->ui : 50.0 * L->ui + L->bottom_h;
  double top = L->header_h + ((o->hide & RENDER_HIDE_OVERLAY) ? 0.0 : 20.0 * L->ui);
  s->vp[0] = (int)lrint(left);
  s->vp[1] = (int)lrint(top);
  s->vp[2] = (int)lrint(s->width - left - L->right_w - 10.0 * L->ui);
  s->vp[3] = (int)lrint(s->height - top - bottom);
}

/* Wind indicator in a chart: arrow of the horizontal wind's component on the screen. */
static void chart_wind(render_scene *s, const render_input *in, const layout *L, const chart *c,
                       const double wind[3], placer *pl) {
  if (in->o->hide & (RENDER_HIDE_WIND | RENDER_HIDE_OVERLAY)) return;
  double sx = render_dot3(wind, c->ar), sy = render_dot3(wind, c->au);
  double sp = hypot(wind[0], wind[1]);
  double x = s->vp[0] + 18.0 * L->ui, y = s->vp[1] + 22.0 * L->ui;
  double len = 46.0 * L->ui;
  double n = hypot(sx, sy);
  render_scene_rect(s, x - 8.0 * L->ui, y - 14.0 * L->ui, len + 130.0 * L->ui, 28.0 * L->ui,
                    C_PANEL);
  placer_block(pl, x - 8.0 * L->ui, y - 14.0 * L->ui, x + len + 122.0 * L->ui, y + 14.0 * L->ui);
  double cxm = x + 0.5 * len;
  if (n > 1e-9 * (sp + 1e-30) && n > 1e-9) {
    double ux = sx / n, uy = -sy / n;
    arrow2d(s, cxm - 0.5 * len * ux, y - 0.5 * len * uy, cxm + 0.5 * len * ux, y + 0.5 * len * uy,
            fmax(1.5, 3.0 * L->ui), 11.0 * L->ui, C_WIND);
  } else {
    ring2d(s, cxm, y, 6.0 * L->ui, C_WIND, 2.0 * L->ui);
  }
  render_scene_label(s, x + len + 10.0 * L->ui, y, L->f_label, RENDER_AX_LEFT, RENDER_AY_MIDDLE, 0,
                     0, C_WIND, "wind %.1f m/s", sp);
}

/* ---- profile view ------------------------------------------------------------------ */
static int view_profile(render_scene *s, const render_input *in, char *err, size_t errlen) {
  (void)err;
  (void)errlen;
  const sim_model *m = in->m;
  const render_state *st = in->st;
  const render_opts *o = in->o;
  view_base v;
  view_begin(s, in, VIEW_CHART, &v);
  const layout L = v.L;
  const int ia = v.ia;
  const double *wind = v.wind, *R = v.R;
  double a = o->profile_axis_given ? o->profile_azimuth_rad : atan2(m->wind_dir[1], m->wind_dir[0]);
  chart c;
  c.ar[0] = cos(a);
  c.ar[1] = sin(a);
  c.ar[2] = 0.0;
  c.au[0] = c.au[1] = 0.0;
  c.au[2] = 1.0;
  double back[3];
  render_cross3(c.ar, c.au, back);
  double brad = mesh_radius(in->mesh);
  double lo0 = 1e30, hi0 = -1e30, lo1 = 0.0, hi1 = -1e30, dext = 1.0;
#define PROF_ADD(P, rr)                                                                            \
  do {                                                                                             \
    double h_ = render_dot3((P), c.ar), v_ = (P)[2];                                               \
    lo0 = fmin(lo0, h_ - (rr));                                                                    \
    hi0 = fmax(hi0, h_ + (rr));                                                                    \
    lo1 = fmin(lo1, v_ - (rr));                                                                    \
    hi1 = fmax(hi1, v_ + (rr));                                                                    \
    dext = fmax(dext, fabs(render_dot3((P), back)) + (rr) + 1.0);                                  \
  } while (0)
  for (int i = 0; i < m->n_nodes; i++)
    PROF_ADD(st->pos + 3 * i, 0.0);
  for (int f = 0; f < st->n_frames; f++)
    for (int i = 0; i < m->n_nodes; i++)
      PROF_ADD(st->frames[f].pos + 3 * i, 0.0);
  for (int i = 0; i < st->trace.n; i++)
    PROF_ADD(st->trace.pos + 3 * i, 0.0);
  const double *pa = ia >= 0 ? st->pos + 3 * m->point_node[ia] : NULL;
  if (pa) PROF_ADD(pa, brad);
  for (int i = 0; i < m->n_points; i++)
    PROF_ADD(st->pos + 3 * m->point_node[i], 0.5 * m->points[i].diameter_m);
#undef PROF_ADD
  double span = fmax(hi0 - lo0, hi1 - lo1);
  lo1 = fmin(lo1, -0.02 * span);
  chart_fit(s, &c, lo0, hi0, lo1, hi1, 0.05);
  /* keep the ground near the bottom: shift up when there is room below */
  if (c.y0 < -0.04 * span) {
    double sh0 = -0.04 * span - c.y0;
    c.y0 += sh0;
    c.y1 += sh0;
  }
  render_scene_ortho(s, c.ar, c.au, c.x0, c.x1, c.y0, c.y1, dext + 10.0);
  shading sh = {.ortho = 1};
  memcpy(sh.back, back, sizeof back);

  char xl[96];
  double adeg = fmod(a / SIM_DEG + 360.0, 360.0);
  snprintf(xl, sizeof xl, "horizontal distance along %.0f\xc2\xb0 (m)%s", adeg,
           o->profile_axis_given ? "" : ", the mean wind direction");
  chart_grid(s, &c, &L, xl, "height z (m)", (o->hide & RENDER_HIDE_OVERLAY) != 0);
  /* the ground: earth below z = 0 */
  if (!(o->hide & RENDER_HIDE_GROUND)) {
    double g0[3], g1[3], g2[3], g3[3];
    chart_point(&c, c.x0, c.y0, -dext, back, g0);
    chart_point(&c, c.x1, c.y0, -dext, back, g1);
    chart_point(&c, c.x1, 0.0, -dext, back, g2);
    chart_point(&c, c.x0, 0.0, -dext, back, g3);
    render_scene_tri(s, RENDER_LAYER_UNDER, g0, g1, g2, C_EARTH, C_EARTH, C_EARTH);
    render_scene_tri(s, RENDER_LAYER_UNDER, g0, g2, g3, C_EARTH, C_EARTH, C_EARTH);
    render_scene_seg(s, RENDER_LAYER_UNDER, g3, g2, C_EARTH_LINE, fmax(1.5, 2.0 * L.ui));
  }
  placer pl = {
      .bx0 = s->vp[0], .by0 = s->vp[1], .bx1 = s->vp[0] + s->vp[2], .by1 = s->vp[1] + s->vp[3]};
  /* earlier frames, lighter the older */
  for (int f = 0; f < st->n_frames; f++) {
    double w = st->n_frames > 1 ? (double)f / (st->n_frames - 1) : 1.0;
    unsigned char col[4] = {(unsigned char)lrint(185 - 60 * w), (unsigned char)lrint(192 - 55 * w),
                            (unsigned char)lrint(206 - 40 * w), 255};
    draw_tethers(s, in, st->frames[f].pos, st->frames[f].elem_broken, RENDER_LAYER_UNDER,
                 fmax(1.0, 1.6 * L.ui), col);
    if (ia >= 0) {
      const double *pf = st->frames[f].pos + 3 * m->point_node[ia];
      int nseg = 32;
      double r = fmax(brad, 0.5 * m->points[ia].diameter_m);
      for (int k = 0; k < nseg; k++) {
        double t0 = 2.0 * SIM_PI * k / nseg, t1 = 2.0 * SIM_PI * (k + 1) / nseg, p0[3], p1[3];
        double h = render_dot3(pf, c.ar);
        chart_point(&c, h + r * cos(t0), pf[2] + r * sin(t0), -dext * 0.5, back, p0);
        chart_point(&c, h + r * cos(t1), pf[2] + r * sin(t1), -dext * 0.5, back, p1);
        render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, col, fmax(1.0, 1.4 * L.ui));
      }
    }
  }
  /* the aerostat's locus */
  if (st->trace.n > 1) {
    for (int i = 1; i < st->trace.n; i++) {
      double p0[3], p1[3];
      const double *q0 = st->trace.pos + 3 * (i - 1), *q1 = st->trace.pos + 3 * i;
      chart_point(&c, render_dot3(q0, c.ar), q0[2], dext * 0.9, back, p0);
      chart_point(&c, render_dot3(q1, c.ar), q1[2], dext * 0.9, back, p1);
      render_scene_seg(s, RENDER_LAYER_WORLD, p0, p1, C_TRACE, fmax(1.0, 1.3 * L.ui));
    }
  }
  draw_tethers(s, in, st->pos, st->elem_broken, RENDER_LAYER_WORLD, L.lw_tether, NULL);
  draw_points(s, in, &sh, st->pos, 3.0 * s->world_per_px * L.ui, R, 1, &L);
  if (pa) {
    double len[3];
    axes_lengths(in, 26.0 * L.ui * s->world_per_px, len);
    body_axes(s, in, &sh, pa, R, len, fmax(1.2, 1.8 * L.ui), 0, &pl, &L);
  }
  block_points(s, in, st->pos, &pl, 5.0 * L.ui);
  chart_wind(s, in, &L, &c, wind, &pl);
  point_labels(s, in, st->pos, &pl, &L);
  if (!(o->hide & RENDER_HIDE_LABELS) && ia >= 0)
    for (int f = st->n_frames - 1; f >= 0; f--) {
      double px[2], pn[2];
      const double *pf = st->frames[f].pos + 3 * m->point_node[ia];
      if (!render_scene_project(s, pf, px, NULL)) continue;
      /* a frame that sits on a later one (a system at rest) gets no label of its own */
      int crowded = 0;
      for (int g = f + 1; g <= st->n_frames && !crowded; g++) {
        const double *pg =
            (g == st->n_frames ? st->pos : st->frames[g].pos) + 3 * m->point_node[ia];
        if (render_scene_project(s, pg, pn, NULL) &&
            hypot(pn[0] - px[0], pn[1] - px[1]) < 8.0 * L.ui)
          crowded = 1;
      }
      if (crowded) continue;
      static const int pref[4] = {2, 5, 1, 0};
      char t[32];
      snprintf(t, sizeof t, "%.4g s", st->frames[f].t);
      place_label(s, &pl, in, px[0], px[1], 10.0 * L.ui, L.f_small, 0, C_TEXT2, 0, pref, 4, t);
    }
  header(s, in, &L, "Profile view", pa ? pa[2] : -1e30, wind);
  colorbar(s, in, &L, L.header_h, s->vp[3]);
  char leg[512];
  if (st->n_frames > 0)
    snprintf(leg, sizeof leg,
             "Side projection, equal scales. Grey: %d earlier instant%s (older lighter); colour: t "
             "= %.2f s%s",
             st->n_frames, st->n_frames == 1 ? "" : "s", st->t,
             st->trace.n > 1 ? "; dark line: aerostat locus" : "");
  else
    snprintf(leg, sizeof leg, "Side projection, equal scales; grid %g m%s", c.step,
             st->trace.n > 1 ? "; dark line: aerostat locus" : "");
  legend(s, in, &L, leg);
  return 0;
}

/* ---- track view -------------------------------------------------------------------- */
static int view_track(render_scene *s, const render_input *in, char *err, size_t errlen) {
  (void)err;
  (void)errlen;
  const sim_model *m = in->m;
  const render_state *st = in->st;
  const render_opts *o = in->o;
  view_base v;
  view_begin(s, in, VIEW_CHART, &v);
  const layout L = v.L;
  const int ia = v.ia;
  const double *wind = v.wind, *eul = v.eul, *R = v.R;
  const double *pa = ia >= 0 ? st->pos + 3 * m->point_node[ia] : NULL;
  double brad = mesh_radius(in->mesh);
  chart c = {.ar = {1, 0, 0}, .au = {0, 1, 0}};
  double back[3] = {0, 0, 1};
  double lo0 = 1e30, hi0 = -1e30, lo1 = 1e30, hi1 = -1e30, ztop = 1.0;
  for (int i = 0; i < m->n_nodes; i++)
    ztop = fmax(ztop, fabs(st->pos[3 * i + 2]));
  int fit_trace = st->trace.n > 1 && pa;
  if (fit_trace) {
    for (int i = 0; i < st->trace.n; i++) {
      const double *q = st->trace.pos + 3 * i;
      lo0 = fmin(lo0, q[0]);
      hi0 = fmax(hi0, q[0]);
      lo1 = fmin(lo1, q[1]);
      hi1 = fmax(hi1, q[1]);
    }
    lo0 = fmin(lo0, pa[0] - brad);
    hi0 = fmax(hi0, pa[0] + brad);
    lo1 = fmin(lo1, pa[1] - brad);
    hi1 = fmax(hi1, pa[1] + brad);
    double minext = 6.0 * fmax(2.0 * brad, 1.0);
    double cx = 0.5 * (lo0 + hi0), cy = 0.5 * (lo1 + hi1);
    if (hi0 - lo0 < minext) {
      lo0 = cx - 0.5 * minext;
      hi0 = cx + 0.5 * minext;
    }
    if (hi1 - lo1 < minext) {
      lo1 = cy - 0.5 * minext;
      hi1 = cy + 0.5 * minext;
    }
    lo0 -= brad;
    hi0 += brad;
    lo1 -= brad;
    hi1 += brad;
  } else {
    for (int i = 0; i < m->n_nodes; i++) {
      const double *q = st->pos + 3 * i;
      lo0 = fmin(lo0, q[0]);
      hi0 = fmax(hi0, q[0]);
      lo1 = fmin(lo1, q[1]);
      hi1 = fmax(hi1, q[1]);
    }
    if (pa) {
      lo0 = fmin(lo0, pa[0] - brad);
      hi0 = fmax(hi0, pa[0] + brad);
      lo1 = fmin(lo1, pa[1] - brad);
      hi1 = fmax(hi1, pa[1] + brad);
    }
  }
  chart_fit(s, &c, lo0, hi0, lo1, hi1, 0.06);
  double zext = ztop + brad + 10.0;
  render_scene_ortho(s, c.ar, c.au, c.x0, c.x1, c.y0, c.y1, zext);
  /* ortho view z runs toward the viewer = +Z: higher is nearer */
  shading sh = {.ortho = 1};
  memcpy(sh.back, back, sizeof back);
  chart_grid(s, &c, &L, "x (m)", "y (m)", (o->hide & RENDER_HIDE_OVERLAY) != 0);
  placer pl = {
      .bx0 = s->vp[0], .by0 = s->vp[1], .bx1 = s->vp[0] + s->vp[2], .by1 = s->vp[1] + s->vp[3]};
  draw_tethers(s, in, st->pos, st->elem_broken, RENDER_LAYER_WORLD, L.lw_tether, NULL);
  draw_points(s, in, &sh, st->pos, 4.0 * s->world_per_px * L.ui, R, 0, &L);
  /* trace and heading marks, above everything but the current body */
  if (st->trace.n > 1) {
    double zt = ztop + 2.0;
    for (int i = 1; i < st->trace.n; i++) {
      const double *q0 = st->trace.pos + 3 * (i - 1), *q1 = st->trace.pos + 3 * i;
      double p0[3] = {q0[0], q0[1], zt}, p1[3] = {q1[0], q1[1], zt};
      render_scene_seg(s, RENDER_LAYER_UNDER, p0, p1, C_TRACE, fmax(1.0, 1.5 * L.ui));
    }
    /* a mark every few samples (about 14 along the trace), none closer than 1.3 marks */
    double mark = 16.0 * L.ui * s->world_per_px;
    int every = st->trace.n > 14 ? (st->trace.n - 1) / 14 : 1;
    double last[2] = {1e300, 1e300};
    for (int i = 0; i < st->trace.n; i += every) {
      const double *q = st->trace.pos + 3 * i;
      if (hypot(q[0] - last[0], q[1] - last[1]) < 1.3 * mark) continue;
      last[0] = q[0];
      last[1] = q[1];
      double psi = st->trace.psi ? st->trace.psi[i] : eul[0];
      double d[2] = {cos(psi), sin(psi)}, nn[2] = {-d[1], d[0]};
      double tip[3] = {q[0] + 0.6 * mark * d[0], q[1] + 0.6 * mark * d[1], zt},
             bl[3] = {q[0] - 0.4 * mark * d[0] + 0.32 * mark * nn[0],
                      q[1] - 0.4 * mark * d[1] + 0.32 * mark * nn[1], zt},
             br[3] = {q[0] - 0.4 * mark * d[0] - 0.32 * mark * nn[0],
                      q[1] - 0.4 * mark * d[1] - 0.32 * mark * nn[1], zt},
             mid[3] = {q[0] - 0.15 * mark * d[0], q[1] - 0.15 * mark * d[1], zt};
      static const unsigned char cm[4] = {30, 120, 190, 235};
      render_scene_tri(s, RENDER_LAYER_UNDER, tip, bl, mid, cm, cm, cm);
      render_scene_tri(s, RENDER_LAYER_UNDER, tip, mid, br, cm, cm, cm);
      double px[2];
      if (render_scene_project(s, q, px, NULL)) {
        double hm = 0.6 * mark / s->world_per_px;
        placer_block(&pl, px[0] - hm, px[1] - hm, px[0] + hm, px[1] + hm);
      }
    }
    if (pa) { /* not under the body */
      double px[2];
      if (render_scene_project(s, pa, px, NULL)) {
        double r = proj_radius(s, pa, brad);
        placer_block(&pl, px[0] - r, px[1] - r, px[0] + r, px[1] + r);
      }
    }
    /* time labels at every other mark, where they fit */
    if (st->trace.t && !(o->hide & RENDER_HIDE_LABELS)) {
      int k = 0;
      last[0] = last[1] = 1e300;
      for (int i = 0; i < st->trace.n; i += every) {
        const double *q = st->trace.pos + 3 * i;
        if (hypot(q[0] - last[0], q[1] - last[1]) < 1.3 * mark) continue;
        last[0] = q[0];
        last[1] = q[1];
        double px[2];
        if (k++ % 2 || !render_scene_project(s, q, px, NULL)) continue;
        static const int pref[6] = {0, 1, 3, 2, 4, 5};
        char t[32];
        snprintf(t, sizeof t, "%.4g s", st->trace.t[i]);
        place_label(s, &pl, in, px[0], px[1], 0.6 * mark / s->world_per_px + 2.0 * L.ui, L.f_small,
                    0, C_TEXT2, 0, pref, 6, t);
      }
    }
  }
  /* run events (tether breaks): a red cross where the aerostat was, with what and when */
  for (int i = 0; i < st->n_marks; i++) {
    static const unsigned char cr[4] = {204, 40, 40, 255};
    const double *q = st->marks[i].pos, h = 9.0 * L.ui * s->world_per_px, zt = ztop + 3.0;
    double a0[3] = {q[0] - h, q[1] - h, zt}, a1[3] = {q[0] + h, q[1] + h, zt};
    double b0[3] = {q[0] - h, q[1] + h, zt}, b1[3] = {q[0] + h, q[1] - h, zt};
    render_scene_seg(s, RENDER_LAYER_WORLD, a0, a1, cr, fmax(2.0, 3.0 * L.ui));
    render_scene_seg(s, RENDER_LAYER_WORLD, b0, b1, cr, fmax(2.0, 3.0 * L.ui));
    double px[2];
    if (!render_scene_project(s, q, px, NULL)) continue;
    if (!(o->hide & RENDER_HIDE_LABELS)) {
      static const int pref[6] = {5, 4, 2, 3, 1, 0}; /* above or below first */
      char t[96];
      snprintf(t, sizeof t, "%s, t = %.4g s", st->marks[i].label, st->marks[i].t);
      place_label(s, &pl, in, px[0], px[1], 12.0 * L.ui, L.f_small, 1, cr, 1, pref, 6, t);
    }
    double hm = h / s->world_per_px;
    placer_block(&pl, px[0] - hm, px[1] - hm, px[0] + hm, px[1] + hm);
  }
  if (pa) {
    double len[3];
    axes_lengths(in, 30.0 * L.ui * s->world_per_px, len);
    body_axes(s, in, &sh, pa, R, len, fmax(1.2, 2.0 * L.ui), 1, &pl, &L);
  }
  block_points(s, in, st->pos, &pl, 5.0 * L.ui);
  chart_wind(s, in, &L, &c, wind, &pl);
  /* motion small beside the body: the trace zoomed in an inset, top right of the chart */
  int inset = 0;
  if (fit_trace && !(o->hide & RENDER_HIDE_OVERLAY)) {
    double tlo0 = 1e300, thi0 = -1e300, tlo1 = 1e300, thi1 = -1e300;
    for (int i = 0; i < st->trace.n; i++) {
      tlo0 = fmin(tlo0, st->trace.pos[3 * i]);
      thi0 = fmax(thi0, st->trace.pos[3 * i]);
      tlo1 = fmin(tlo1, st->trace.pos[3 * i + 1]);
      thi1 = fmax(thi1, st->trace.pos[3 * i + 1]);
    }
    double text = fmax(thi0 - tlo0, thi1 - tlo1);
    if (text < 2.0 * brad || text / s->world_per_px < 40.0 * L.ui) {
      double side = fmin(0.42 * s->vp[3], 0.30 * s->vp[2]);
      double ix = s->vp[0] + s->vp[2] - side - 10.0 * L.ui, iy = s->vp[1] + 10.0 * L.ui;
      placer_block(&pl, ix, iy, ix + side, iy + side + 2.0 * L.f_small + 6.0 * L.ui);
      trace_inset(s, in, &L, ix, iy, side, s->world_per_px);
      inset = 1;
    }
  }
  point_labels(s, in, st->pos, &pl, &L);
  header(s, in, &L, "Track view (from above)", pa ? pa[2] : -1e30, wind);
  colorbar(s, in, &L, L.header_h, s->vp[3]);
  char leg[512];
  double psi_deg = fmod(eul[0] / SIM_DEG + 720.0, 360.0);
  if (st->trace.n > 1)
    snprintf(leg, sizeof leg,
             "Top view, equal scales, grid %g m. Trace: %d samples%s; arrows: heading%s; now "
             "%.0f\xc2\xb0",
             c.step, st->trace.n, inset ? " (inset: zoomed, coloured by time)" : "",
             st->trace.psi ? "" : " (into the wind)", psi_deg);
  else
    snprintf(leg, sizeof leg, "Top view, equal scales, grid %g m. Heading %.0f\xc2\xb0%s", c.step,
             psi_deg, st->has_attitude ? "" : " (into the wind)");
  legend(s, in, &L, leg);
  return 0;
}

/* ---- attitude view ----------------------------------------------------------------- */
static int view_attitude(render_scene *s, const render_input *in, char *err, size_t errlen) {
  const sim_model *m = in->m;
  const render_state *st = in->st;
  const render_opts *o = in->o;
  if (render_aerostat_point(m) < 0) {
    snprintf(err, errlen, "attitude view: the model has no aerostat point (is_aerostat)");
    return -1;
  }
  view_base v;
  view_begin(s, in, 318.0, &v);
  const layout L = v.L;
  const int ia = v.ia;
  const double panel_w = v.panel_w;
  const double *wind = v.wind, *eul = v.eul, *R = v.R;
  double vel[3] = {0, 0, 0};
  if (st->has_velocity) memcpy(vel, st->aerostat_vel, sizeof vel);
  const double *pa = st->pos + 3 * m->point_node[ia];
  double brad = fmax(mesh_radius(in->mesh), 0.5);
  double alen[3];
  axes_lengths(in, 0.0, alen);
  /* relative wind arrow pointing at the body */
  double rw[3] = {wind[0] - vel[0], wind[1] - vel[1], wind[2] - vel[2]};
  double rsp = render_norm3(rw);
  double wdir[3] = {rw[0], rw[1], rw[2]};
  if (rsp > 1e-9)
    render_normalize3(wdir);
  else {
    wdir[0] = m->wind_dir[0];
    wdir[1] = m->wind_dir[1];
    wdir[2] = 0.0;
  }
  double wl = 1.1 * brad;
  double wh[3], wt[3];
  /* beside the body's x axis (which points into the wind): raised by 0.8 radius */
  for (int k = 0; k < 3; k++) {
    wh[k] = pa[k] - wdir[k] * 1.25 * brad + (k == 2 ? 0.8 * brad : 0.0);
    wt[k] = wh[k] - wdir[k] * wl;
  }
  int show_wind = !(o->hide & RENDER_HIDE_WIND);
  poi P;
  P.n = 0;
  if (in->mesh)
    for (int i = 0; i < in->mesh->n_vert; i += 1 + in->mesh->n_vert / 1500) {
      double p[3];
      rot(R, in->mesh->pos + 3 * i, p);
      poi_add(&P, pa[0] + p[0], pa[1] + p[1], pa[2] + p[2]);
    }
  poi_ball(&P, pa, brad);
  if (!(o->hide & RENDER_HIDE_AXES))
    for (int k = 0; k < 3; k++)
      poi_add(&P, pa[0] + 1.1 * alen[k] * R[k], pa[1] + 1.1 * alen[k] * R[3 + k],
              pa[2] + 1.1 * alen[k] * R[6 + k]);
  if (show_wind) {
    poi_add(&P, wt[0], wt[1], wt[2]);
    poi_add(&P, wh[0], wh[1], wh[2]);
  }
  shading sh;
  double ext = 4.0 * brad;
  camera_fit(s, &o->camera, P.p, P.n, pa, 0, &ext, &sh);
  int content[4];
  memcpy(content, s->vp, sizeof content);
  int full[4] = {0, (int)lrint(L.header_h - 6.0 * L.ui), s->width,
                 s->height - (int)lrint(L.header_h - 6.0 * L.ui)};
  render_scene_widen(s, full);
  /* a horizontal reference grid just below the body */
  double gz = pa[2] - 1.08 * brad;
  if (!(o->hide & RENDER_HIDE_GROUND)) {
    double g = render_nice_step(3.0 * brad, 6), h = ceil(1.6 * brad / g) * g;
    static const unsigned char cg[4] = {176, 188, 204, 255};
    for (double x = -h; x <= h + 1e-9; x += g) {
      double p0[3] = {pa[0] + x, pa[1] - h, gz}, p1[3] = {pa[0] + x, pa[1] + h, gz};
      double q0[3] = {pa[0] - h, pa[1] + x, gz}, q1[3] = {pa[0] + h, pa[1] + x, gz};
      render_scene_seg(s, RENDER_LAYER_WORLD, p0, p1, cg, fmax(1.0, L.ui));
      render_scene_seg(s, RENDER_LAYER_WORLD, q0, q1, cg, fmax(1.0, L.ui));
    }
  }
  draw_tethers(s, in, st->pos, st->elem_broken, RENDER_LAYER_WORLD, fmax(2.0, 3.5 * L.ui), NULL);
  draw_points(s, in, &sh, st->pos, 0.05 * brad, R, 0, &L);
  placer pl = {.bx0 = content[0],
               .by0 = content[1],
               .bx1 = content[0] + content[2],
               .by1 = content[1] + content[3]};
  body_axes(s, in, &sh, pa, R, alen, fmax(1.5, 3.0 * L.ui), 1, &pl, &L);
  if (show_wind) {
    emit_arrow(s, RENDER_LAYER_WORLD, &sh, wt, wh, fmax(2.0, 4.0 * L.ui), 0.3 * wl, 0.09 * wl,
               C_WIND);
    double px[2];
    double ph[2];
    if (render_scene_project(s, wt, px, NULL) && render_scene_project(s, wh, ph, NULL) &&
        !(o->hide & RENDER_HIDE_LABELS)) {
      double pad = 6.0 * L.ui;
      placer_block(&pl, fmin(px[0], ph[0]) - pad, fmin(px[1], ph[1]) - pad,
                   fmax(px[0], ph[0]) + pad, fmax(px[1], ph[1]) + pad);
      static const int pref[6] = {5, 4, 1, 0, 2, 3};
      char t[64];
      snprintf(t, sizeof t, "relative wind %.1f m/s", rsp);
      place_label(s, &pl, in, 0.5 * (px[0] + ph[0]), 0.5 * (px[1] + ph[1]),
                  0.5 * fabs(ph[1] - px[1]) + 8.0 * L.ui, L.f_label, 1, C_WIND, 1, pref, 6, t);
    }
  }
  header(s, in, &L, "Aerostat attitude", pa[2], wind);
  colorbar(s, in, &L, L.header_h, content[3]);
  if (!(o->hide & RENDER_HIDE_OVERLAY)) {
    triad(s, &L, content[0] + 50.0 * L.ui, content[1] + content[3] - 50.0 * L.ui);
    /* readout panel */
    double x = 16.0 * L.ui, y = L.header_h + 8.0 * L.ui, w = panel_w - 16.0 * L.ui;
    double lh = 1.55 * L.f_label, y0 = y;
    double alpha, beta;
    render_alpha_beta(R, wind, vel, &alpha, &beta);
    char lines[32][RENDER_LABEL_MAX];
    int bold[32], n = 0;
#define LINE(B, ...)                                                                               \
  do {                                                                                             \
    if (n < 32) {                                                                                  \
      snprintf(lines[n], RENDER_LABEL_MAX, __VA_ARGS__);                                           \
      bold[n++] = (B);                                                                             \
    }                                                                                              \
  } while (0)
    double psi_deg = fmod(eul[0] / SIM_DEG + 720.0, 360.0);
    LINE(1, "Attitude%s", st->has_attitude ? "" : " (point mass: assumed)");
    LINE(0, "heading \xcf\x88\t%.1f\xc2\xb0", psi_deg);
    LINE(0, "pitch \xce\xb8\t%.1f\xc2\xb0", nz(eul[1] / SIM_DEG, 0.1));
    LINE(0, "roll \xcf\x86\t%.1f\xc2\xb0", nz(eul[2] / SIM_DEG, 0.1));
    LINE(1, "Air");
    LINE(0, "angle of attack \xce\xb1\t%.1f\xc2\xb0", nz(alpha / SIM_DEG, 0.1));
    LINE(0, "sideslip \xce\xb2\t%.1f\xc2\xb0", nz(beta / SIM_DEG, 0.1));
    double wdeg = fmod(atan2(wind[1], wind[0]) / SIM_DEG + 360.0, 360.0);
    LINE(0, "wind\t%.2f m/s toward %.0f\xc2\xb0", hypot(wind[0], wind[1]), wdeg);
    if (fabs(wind[2]) > 1e-3) LINE(0, "vertical wind\t%.2f m/s", wind[2]);
    LINE(0, "relative air speed\t%.2f m/s", rsp);
    LINE(1, "Tether loads at the aerostat");
    int nl = 0;
    for (int l = 0; l < m->n_lines && n < 28; l++) {
      const sim_line_def *ld = &m->lines[l];
      int e = -1;
      if (ld->point_b == ia)
        e = m->line_elem0[l] + ld->n_elements - 1;
      else if (ld->point_a == ia)
        e = m->line_elem0[l];
      if (e < 0) continue;
      double t = in->tension[e];
      if (t >= 1000.0)
        LINE(0, "%s\t%.2f kN", ld->name, t / 1000.0);
      else
        LINE(0, "%s\t%.0f N", ld->name, t);
      nl++;
    }
    if (!nl) LINE(0, "(no line attached)");
    LINE(1, "Position");
    LINE(0, "x, y\t%.1f m, %.1f m", nz(pa[0], 0.1), nz(pa[1], 0.1));
    LINE(0, "height z\t%.1f m", nz(pa[2], 0.1));
#undef LINE
    double hpanel = n * lh + 12.0 * L.ui;
    render_scene_rect(s, x - 6.0 * L.ui, y0 - 4.0 * L.ui, w, hpanel, C_PANEL);
    render_scene_line2d(s, x - 6.0 * L.ui, y0 - 4.0 * L.ui, x - 6.0 * L.ui + w, y0 - 4.0 * L.ui,
                        C_PANEL_EDGE, 1.0);
    render_scene_line2d(s, x - 6.0 * L.ui, y0 - 4.0 * L.ui + hpanel, x - 6.0 * L.ui + w,
                        y0 - 4.0 * L.ui + hpanel, C_PANEL_EDGE, 1.0);
    for (int i = 0; i < n; i++) {
      double yy = y0 + i * lh + 0.5 * lh + 2.0 * L.ui;
      char *tab = strchr(lines[i], '\t');
      if (tab) *tab = 0;
      render_scene_label(s, x + (bold[i] ? 0.0 : 10.0 * L.ui), yy, L.f_label, RENDER_AX_LEFT,
                         RENDER_AY_MIDDLE, bold[i], 0, bold[i] ? C_TEXT : C_TEXT2, "%s", lines[i]);
      if (tab)
        render_scene_label(s, x - 6.0 * L.ui + w - 12.0 * L.ui, yy, L.f_label, RENDER_AX_RIGHT,
                           RENDER_AY_MIDDLE, 0, 0, C_TEXT, "%s", tab + 1);
    }
    legend(s, in, &L,
           "Body axes x forward (red), y left (green), z up (blue). Grid: horizontal, just below "
           "the body.");
  }
  return 0;
}

/* ---- error view -------------------------------------------------------------------- */

/* A 2-D chart panel in pixels: [x0, x1] x [y0, y1] of data shown in the rectangle
 * (px, py, pw, ph), y up. */
typedef struct panel2d {
  double px, py, pw, ph;
  double x0, x1, y0, y1;
} panel2d;

static void p2d(const panel2d *p, double x, double y, double out[2]) {
  out[0] = p->px + (x - p->x0) / (p->x1 - p->x0) * p->pw;
  out[1] = p->py + p->ph - (y - p->y0) / (p->y1 - p->y0) * p->ph;
}

/* Frame, grid, ticks and axis titles of a panel with steps sx, sy. */
static void panel_axes(render_scene *s, const panel2d *p, const layout *L, double sx, double sy,
                       const char *xlabel, const char *ylabel) {
  double lw = fmax(1.0, L->ui), tk = 5.0 * L->ui;
  render_scene_rect(s, p->px, p->py, p->pw, p->ph, C_WHITE);
  for (double a = ceil(p->x0 / sx - 1e-9) * sx; a <= p->x1 + 1e-9 * sx; a += sx) {
    double q[2];
    p2d(p, a, p->y0, q);
    render_scene_line2d(s, q[0], p->py, q[0], p->py + p->ph, C_CHART_GRID, lw);
    render_scene_line2d(s, q[0], p->py + p->ph, q[0], p->py + p->ph + tk, C_FRAME, lw);
    char b[32];
    fmt_tick(b, sizeof b, a, sx);
    render_scene_label(s, q[0], p->py + p->ph + tk + 2.0 * L->ui, L->f_tick, RENDER_AX_CENTER,
                       RENDER_AY_TOP, 0, 0, C_TEXT, "%s", b);
  }
  for (double b0 = ceil(p->y0 / sy - 1e-9) * sy; b0 <= p->y1 + 1e-9 * sy; b0 += sy) {
    double q[2];
    p2d(p, p->x0, b0, q);
    render_scene_line2d(s, p->px, q[1], p->px + p->pw, q[1], C_CHART_GRID, lw);
    render_scene_line2d(s, p->px - tk, q[1], p->px, q[1], C_FRAME, lw);
    char b[32];
    fmt_tick(b, sizeof b, b0, sy);
    render_scene_label(s, p->px - tk - 3.0 * L->ui, q[1], L->f_tick, RENDER_AX_RIGHT,
                       RENDER_AY_MIDDLE, 0, 0, C_TEXT, "%s", b);
  }
  double X0 = p->px, Y0 = p->py, X1 = p->px + p->pw, Y1 = p->py + p->ph;
  render_scene_line2d(s, X0, Y0, X1, Y0, C_FRAME, lw);
  render_scene_line2d(s, X0, Y1, X1, Y1, C_FRAME, lw);
  render_scene_line2d(s, X0, Y0, X0, Y1, C_FRAME, lw);
  render_scene_line2d(s, X1, Y0, X1, Y1, C_FRAME, lw);
  render_scene_label(s, 0.5 * (X0 + X1), Y1 + tk + 4.0 * L->ui + 1.25 * L->f_tick, L->f_label,
                     RENDER_AX_CENTER, RENDER_AY_TOP, 0, 0, C_TEXT2, "%s", xlabel);
  render_scene_label(s, X0 - tk - 3.0 * L->ui, Y0 - 6.0 * L->ui, L->f_label, RENDER_AX_LEFT,
                     RENDER_AY_BASELINE, 0, 0, C_TEXT2, "%s", ylabel);
}

/* The colour of sample time t in [t0, t1]. */
static void time_color(double t, double t0, double t1, unsigned char c[4]) {
  render_colormap(t1 > t0 ? (t - t0) / (t1 - t0) : 1.0, c);
}

/* The controlled point's (receiver's) error from its target, in cm (seed 000 eq 22,
 * Fig. 7): left, the focal-plane components as a scatter coloured by time (equal
 * scales); right, E(t) = |p - p_d| with E_max marked; a time colour bar. */
static int view_error(render_scene *s, const render_input *in, char *err, size_t errlen) {
  const render_state *st = in->st;
  const render_opts *o = in->o;
  const render_focal *f = &st->focal;
  if (f->n < 1) {
    snprintf(err, errlen,
             "error view: the run has no controlled point with a target (control.point and "
             "control.target in the scenario)");
    return -1;
  }
  layout L = make_layout(s, o);
  s->ui = L.ui;
  double ui = L.ui;
  /* no world geometry: an ortho camera over the image keeps the GL pass trivial */
  static const double ar[3] = {1, 0, 0}, au[3] = {0, 1, 0};
  render_scene_ortho(s, ar, au, 0, s->width, 0, s->height, 1.0);
  const sim_model *m = in->m;
  int ia = render_aerostat_point(m);
  double wind[3];
  render_wind_at_aerostat(m, st, wind);
  header(s, in, &L, "Receiver error in the focal plane",
         ia >= 0 ? st->pos[3 * m->point_node[ia] + 2] : -1e30, wind);

  const double cm = 100.0;
  double t0 = f->t[0], t1 = f->t[f->n - 1];
  double rmax = 0.0, emax_shown = 0.0;
  for (int i = 0; i < f->n; i++) {
    rmax = fmax(rmax, fmax(fabs(f->uv[2 * i]), fabs(f->uv[2 * i + 1])));
    emax_shown = fmax(emax_shown, f->e[i]);
  }
  double emax = fmax(f->e_max_m, emax_shown);
  rmax = fmax(rmax * cm, 0.1) * 1.12;
  double sr = render_nice_step(2.0 * rmax, 6);
  rmax = ceil(rmax / sr - 1e-9) * sr;
  /* layout: the square scatter left, the strip right, a time bar under the strip */
  double top = L.header_h + 24.0 * ui, bottom = s->height - L.bottom_h - 48.0 * ui;
  double left = 74.0 * ui, right = s->width - 24.0 * ui;
  double side = fmin(bottom - top, 0.46 * (right - left));
  panel2d sc = {left, top, side, side, -rmax, rmax, -rmax, rmax};
  panel_axes(s, &sc, &L, sr, sr, "u: horizontal in the focal plane (cm)",
             "v: up the focal plane (cm)");
  double cross[2];
  p2d(&sc, 0, 0, cross);
  double dot = fmax(2.0, 3.0 * ui);
  /* the target: a reticle open at its centre (a sample there stays visible) */
  for (int k = 0; k < 4; k++) {
    double dx = k == 0 ? 1 : k == 1 ? -1 : 0, dy = k == 2 ? 1 : k == 3 ? -1 : 0;
    double r0 = dot + 2.0 * ui, r1 = dot + 10.0 * ui;
    render_scene_line2d(s, cross[0] + r0 * dx, cross[1] + r0 * dy, cross[0] + r1 * dx,
                        cross[1] + r1 * dy, C_TEXT2, fmax(1.0, ui));
  }
  int imax = 0;
  for (int i = 1; i < f->n; i++) { /* the path first, the samples on top */
    unsigned char c[4];
    time_color(f->t[i], t0, t1, c);
    double q0[2], q[2];
    p2d(&sc, f->uv[2 * i - 2] * cm, f->uv[2 * i - 1] * cm, q0);
    p2d(&sc, f->uv[2 * i] * cm, f->uv[2 * i + 1] * cm, q);
    /* stopped short of the dots, which it would cover (overlay lines draw last) */
    double dx = q[0] - q0[0], dy = q[1] - q0[1], l = hypot(dx, dy), cut = 0.5 * dot + 1.0;
    if (l <= 2.0 * cut) continue;
    dx /= l;
    dy /= l;
    render_scene_line2d(s, q0[0] + cut * dx, q0[1] + cut * dy, q[0] - cut * dx, q[1] - cut * dy, c,
                        fmax(1.0, 0.8 * ui));
  }
  for (int i = 0; i < f->n; i++) {
    if (f->e[i] > f->e[imax]) imax = i;
    unsigned char c[4];
    time_color(f->t[i], t0, t1, c);
    double q[2];
    p2d(&sc, f->uv[2 * i] * cm, f->uv[2 * i + 1] * cm, q);
    /* a dot as a short thick segment: segments draw in order, after the grid and path */
    render_scene_line2d(s, q[0] - 0.5 * dot, q[1], q[0] + 0.5 * dot, q[1], c, dot);
  }
  { /* the largest sampled error: a ring */
    double q[2];
    p2d(&sc, f->uv[2 * imax] * cm, f->uv[2 * imax + 1] * cm, q);
    double r = 6.0 * ui;
    for (int k = 0; k < 24; k++) {
      double a0 = 2.0 * SIM_PI * k / 24.0, a1 = 2.0 * SIM_PI * (k + 1) / 24.0;
      render_scene_line2d(s, q[0] + r * cos(a0), q[1] + r * sin(a0), q[0] + r * cos(a1),
                          q[1] + r * sin(a1), C_TEXT, fmax(1.2, 1.5 * ui));
    }
  }
  render_scene_label(s, sc.px + 6.0 * ui, sc.py + 6.0 * ui, L.f_small, RENDER_AX_LEFT,
                     RENDER_AY_TOP, 0, 1, C_TEXT2, "+ target (p_d);  ring: largest sampled E");

  /* the strip E(t) */
  double gap = 96.0 * ui;
  double ex = sc.px + side + gap, ew = right - ex;
  double eh = fmax(40.0 * ui, side - 70.0 * ui);
  double etop = fmax(emax * cm, 0.1) * 1.15;
  double se = render_nice_step(etop, 5);
  etop = ceil(etop / se - 1e-9) * se;
  double st_t = render_nice_step(t1 > t0 ? t1 - t0 : 1.0, 6);
  double tx0 = t1 > t0 ? t0 : t0 - 0.5, tx1 = t1 > t0 ? t1 : t0 + 0.5;
  panel2d es = {ex, top, ew, eh, tx0, tx1, 0.0, etop};
  if (ew > 60.0 * ui) {
    panel_axes(s, &es, &L, st_t, se, "t (s)", "E = |p - p_d| (cm)");
    for (int i = 1; i < f->n; i++) {
      unsigned char c[4];
      time_color(f->t[i], t0, t1, c);
      double a[2], b[2];
      p2d(&es, f->t[i - 1], f->e[i - 1] * cm, a);
      p2d(&es, f->t[i], f->e[i] * cm, b);
      render_scene_line2d(s, a[0], a[1], b[0], b[1], c, fmax(1.2, 1.6 * ui));
    }
    /* E_max: dashed level and a dot at its time */
    double a[2], b[2];
    p2d(&es, tx0, emax * cm, a);
    p2d(&es, tx1, emax * cm, b);
    for (double x = a[0]; x < b[0]; x += 10.0 * ui)
      render_scene_line2d(s, x, a[1], fmin(x + 5.0 * ui, b[0]), a[1], C_TEXT, fmax(1.0, ui));
    double q[2];
    p2d(&es, f->t_e_max_s, emax * cm, q);
    render_scene_line2d(s, q[0] - 1.5 * dot, q[1], q[0] + 1.5 * dot, q[1], C_TEXT, 3.0 * dot);
    render_scene_label(
        s, fmin(q[0] + 8.0 * ui, es.px + es.pw - 4.0 * ui), q[1] - 6.0 * ui, L.f_label,
        q[0] + 8.0 * ui > es.px + 0.6 * es.pw ? RENDER_AX_RIGHT : RENDER_AX_LEFT,
        RENDER_AY_BASELINE, 1, 1, C_TEXT, "E_max = %.2f cm at t = %.1f s", emax * cm, f->t_e_max_s);
    /* time colour bar */
    double by = top + eh + 62.0 * ui, bh = 10.0 * ui;
    int nb = 64;
    for (int k = 0; k < nb; k++) {
      unsigned char c[4];
      render_colormap((k + 0.5) / nb, c);
      render_scene_rect(s, ex + ew * k / nb, by, ew / nb + 0.5, bh, c);
    }
    render_scene_label(s, ex, by + bh + 3.0 * ui, L.f_small, RENDER_AX_LEFT, RENDER_AY_TOP, 0, 0,
                       C_TEXT2, "%.1f s", t0);
    render_scene_label(s, ex + ew, by + bh + 3.0 * ui, L.f_small, RENDER_AX_RIGHT, RENDER_AY_TOP, 0,
                       0, C_TEXT2, "%.1f s", t1);
    render_scene_label(s, ex + 0.5 * ew, by + bh + 3.0 * ui, L.f_small, RENDER_AX_CENTER,
                       RENDER_AY_TOP, 0, 0, C_TEXT2, "sample time (colour)");
  }
  char leg[256];
  snprintf(leg, sizeof leg,
           "Focal plane: through the target, normal to target - hemisphere centre. %d samples; "
           "E_max over every sample",
           f->n);
  legend(s, in, &L, leg);
  return 0;
}

int render_views_build(render_scene *s, const render_input *in, char *err, size_t errlen) {
  switch (in->o->view) {
  case RENDER_VIEW_SYSTEM:
    return view_system(s, in, err, errlen);
  case RENDER_VIEW_PROFILE:
    return view_profile(s, in, err, errlen);
  case RENDER_VIEW_TRACK:
    return view_track(s, in, err, errlen);
  case RENDER_VIEW_ATTITUDE:
    return view_attitude(s, in, err, errlen);
  case RENDER_VIEW_ERROR:
    return view_error(s, in, err, errlen);
  default:
    snprintf(err, errlen, "unknown view %d", (int)in->o->view);
    return -1;
  }
}
