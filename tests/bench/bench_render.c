/* tests/bench/bench_render.c - `make bench`: cost of one PNG, end to end.
 *
 * Seed 000's LAR spherical system in static equilibrium in a 10 m/s power-law wind:
 * each view at 1280 x 720 (supersample 2, PNG level 1), and the system view also at
 * supersample 1 and 3 and with PNG levels 6 and 9. "End to end" = render_png(): scene
 * from the model and a state copy, GL draw, filter, labels, PNG bytes in memory.
 * Best and median of 15 renders after one warm-up on a context created once (the
 * per-worker case); the context creation itself (GL context, fonts, shader warm-up)
 * is timed separately. The budget of issue 7: system view 1280 x 720 <= 150 ms.
 * The images are written to /tmp/aerotether-bench-<view>.png for a look.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "render/render.h"
#include "sim/consts.h"
#include "sim/statics.h"
#include "tests/models.h"

#define REPS 15

static double now_ms(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return 1e3 * (double)ts.tv_sec + 1e-6 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
  double x = *(const double *)a, y = *(const double *)b;
  return (x > y) - (x < y);
}

static int bench(render_ctx *c, const sim_model *m, const render_state *st, const render_opts *o,
                 const char *label, const char *save) {
  double t[REPS], parts[4] = {0};
  size_t len = 0;
  char err[256];
  for (int r = -1; r < REPS; r++) {
    unsigned char *png = NULL;
    double t0 = now_ms();
    if (render_png(c, m, st, o, &png, &len, err, sizeof err)) {
      printf("%s: %s\n", label, err);
      return 1;
    }
    double dt = now_ms() - t0;
    if (r >= 0) {
      t[r] = dt;
      render_timing tm = render_last_timing(c);
      parts[0] += tm.scene_ms / REPS;
      parts[1] += tm.gl_ms / REPS;
      parts[2] += tm.text_ms / REPS;
      parts[3] += tm.png_ms / REPS;
    }
    if (r == REPS - 1 && save) {
      FILE *f = fopen(save, "wb");
      if (f) {
        fwrite(png, 1, len, f);
        fclose(f);
      }
    }
    free(png);
  }
  qsort(t, REPS, sizeof t[0], cmp);
  printf("%-34s best %6.1f ms  median %6.1f ms  (scene %4.1f, GL+filter %5.1f, text %4.1f, "
         "PNG %5.1f)  %7zu bytes\n",
         label, t[0], t[REPS / 2], parts[0], parts[1], parts[2], parts[3], len);
  return 0;
}

int main(void) {
  sim_system_def def;
  tm_lar_spherical(&def, 10.0);
  sim_model *m = NULL;
  sim_error err;
  if (sim_model_create(&def, &m, &err)) {
    printf("model: %s\n", err.message);
    return 1;
  }
  sim_data *d = sim_data_create(m);
  sim_relax_config rc = sim_default_relax_config();
  sim_statics_relax(m, d, &rc, NULL, &err);
  sim_update_outputs(m, d);

  /* a trace and earlier frames, so the track and profile views have work to do */
  int na = m->point_node[4];
  enum { NT = 200, NF = 4 };
  double trace[3 * NT], tt[NT];
  for (int i = 0; i < NT; i++) {
    trace[3 * i] = d->pos[3 * na] - 20.0 + 20.0 * cos(0.02 * i);
    trace[3 * i + 1] = d->pos[3 * na + 1] + 12.0 * sin(0.03 * i);
    trace[3 * i + 2] = d->pos[3 * na + 2];
    tt[i] = 0.5 * i;
  }
  double *fpos = malloc(sizeof(double) * 3 * (size_t)m->n_nodes * NF);
  render_frame fr[NF];
  for (int f = 0; f < NF; f++) {
    for (int i = 0; i < m->n_nodes; i++) {
      double z = d->pos[3 * i + 2];
      fpos[(size_t)f * 3 * (size_t)m->n_nodes + 3 * (size_t)i] =
          d->pos[3 * i] - (NF - f) * 0.04 * z;
      fpos[(size_t)f * 3 * (size_t)m->n_nodes + 3 * (size_t)i + 1] = d->pos[3 * i + 1];
      fpos[(size_t)f * 3 * (size_t)m->n_nodes + 3 * (size_t)i + 2] = z * (1.0 - (NF - f) * 0.01);
    }
    fr[f].t = 10.0 * f;
    fr[f].pos = fpos + (size_t)f * 3 * (size_t)m->n_nodes;
  }
  render_state st;
  memset(&st, 0, sizeof st);
  st.t = 40.0;
  st.pos = d->pos;
  st.elem_tension = d->elem_tension;
  st.trace.n = NT;
  st.trace.pos = trace;
  st.trace.t = tt;
  /* a focal-plane error series for the error view: a slow spiral of a few cm */
  double *fuv = malloc(sizeof(double) * 2 * NT), *fe = malloc(sizeof(double) * NT);
  for (int i = 0; i < NT; i++) {
    double r = 0.02 + 0.0004 * i, a = 0.3 * i;
    fuv[2 * i] = r * cos(a);
    fuv[2 * i + 1] = r * sin(a);
    fe[i] = r;
  }
  st.focal.n = NT;
  st.focal.t = tt;
  st.focal.uv = fuv;
  st.focal.e = fe;
  st.focal.e_max_m = fe[NT - 1];
  st.focal.t_e_max_s = tt[NT - 1];

  char e[256];
  double t0 = now_ms();
  render_ctx *c = render_ctx_create(1920, 1080, e, sizeof e);
  double tc = now_ms() - t0;
  if (!c) {
    printf("render_ctx_create: %s\n", e);
    return 1;
  }
  printf("render bench: LAR spherical, %d nodes, %d elements; context created in %.1f ms\n",
         m->n_nodes, m->n_elements, tc);
  int bad = 0;
  char label[64], path[96];
  for (int v = 0; v < RENDER_VIEW_COUNT; v++) {
    render_opts o = render_default_opts();
    o.view = (render_view)v;
    o.title = "lar-spherical (seed 000), 10 m/s";
    render_state sv = st;
    if (v == RENDER_VIEW_PROFILE) {
      sv.n_frames = NF;
      sv.frames = fr;
    }
    snprintf(label, sizeof label, "%s 1280x720 ss2 png1", render_view_names[v]);
    snprintf(path, sizeof path, "/tmp/aerotether-bench-%s.png", render_view_names[v]);
    bad |= bench(c, m, &sv, &o, label, path);
  }
  render_opts o = render_default_opts();
  o.supersample = 1;
  bad |= bench(c, m, &st, &o, "system 1280x720 ss1 png1", NULL);
  o.supersample = 3;
  bad |= bench(c, m, &st, &o, "system 1280x720 ss3 png1", NULL);
  o.supersample = 2;
  o.compression = 6;
  bad |= bench(c, m, &st, &o, "system 1280x720 ss2 png6", NULL);
  o.compression = 9;
  bad |= bench(c, m, &st, &o, "system 1280x720 ss2 png9", NULL);
  o.compression = -1;
  o.width = 1920;
  o.height = 1080;
  bad |= bench(c, m, &st, &o, "system 1920x1080 ss2 png1", NULL);

  /* the budget, on the median */
  o = render_default_opts();
  double tt2[REPS];
  for (int r = 0; r < REPS; r++) {
    unsigned char *png = NULL;
    size_t len;
    double a = now_ms();
    render_png(c, m, &st, &o, &png, &len, e, sizeof e);
    tt2[r] = now_ms() - a;
    free(png);
  }
  qsort(tt2, REPS, sizeof tt2[0], cmp);
  printf("budget: system 1280x720 median %.1f ms <= 150 ms: %s\n", tt2[REPS / 2],
         tt2[REPS / 2] <= 150.0 ? "ok" : "OVER");
  render_ctx_free(c);
  free(fpos);
  free(fuv);
  free(fe);
  sim_data_free(d);
  sim_model_free(m);
  tm_free(&def);
  return bad;
}
