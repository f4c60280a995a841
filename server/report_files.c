/* server/report_files.c - a CLI run's report from its files (see report_files.h). */
#include "server/report_files.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/file.h"
#include "api/scenario.h"
#include "render/render.h"
#include "server/render_run.h"
#include "server/report.h"

#define MAX_INPUT ((size_t)64 << 20)

static const char *size_arg(void *u, const char *name) {
  (void)u;
  if (strcmp(name, "width") == 0) return "960";
  if (strcmp(name, "height") == 0) return "540";
  return NULL;
}

int report_write_from_dir(const char *dir, const char *path, char *msg, size_t msglen) {
  char sp[4200], rp[4200], cp[4200];
  snprintf(sp, sizeof sp, "%s/scenario.json", dir);
  snprintf(rp, sizeof rp, "%s/summary.json", dir);
  snprintf(cp, sizeof cp, "%s/trajectory.csv", dir);
  size_t sl = 0, rl = 0;
  char *scenario = api_read_file(sp, MAX_INPUT, &sl);
  char *result = api_read_file(rp, MAX_INPUT, &rl);
  int rc = -1;
  api_scenario *sc = NULL;
  api_errors *errs = calloc(1, sizeof *errs);
  report_png views[4], plots[REPORT_MAX_PLOTS];
  int nv = 0, np = 0;
  char *html = NULL;
  if (!scenario || !result || !errs) {
    snprintf(msg, msglen, "cannot read %s or %s", sp, rp);
    goto out;
  }
  if (api_scenario_parse(scenario, sl, &sc, errs)) {
    snprintf(msg, msglen, "%s does not validate", sp);
    goto out;
  }
  msg[0] = 0;
  char err[256];
  render_ctx *ctx = render_ctx_create(RHTTP_MAX_PX, RHTTP_MAX_PX, err, sizeof err);
  if (!ctx) snprintf(msg, msglen, "no views: %s", err);
  static const char *const vnames[4] = {"system", "profile", "track", "attitude"};
  for (int v = 0; ctx && v < 4; v++) {
    rhttp_params p;
    api_errors pe = {0};
    rhttp_parse_params(v, size_arg, NULL, &p, &pe);
    rrun_drawn drawn;
    memset(&drawn, 0, sizeof drawn);
    char m[256];
    if (rrun_recorded(ctx, sc, cp, &p, INFINITY, &views[nv].png, &views[nv].len, &drawn, m,
                      sizeof m) == RRUN_OK) {
      snprintf(views[nv].title, sizeof views[nv].title, "%s view at t = %.6g s", vnames[v],
               drawn.t_s);
      nv++;
    } else if (!msg[0]) {
      snprintf(msg, msglen, "%s view: %s", vnames[v], m);
    }
    rrun_drawn_free(&drawn);
  }
  render_ctx_free(ctx);
  np = report_plots(cp, result, plots, REPORT_MAX_PLOTS);
  if (np < 0) np = 0;
  report_input in = {.name = sc->name,
                     .scenario = scenario,
                     .result = result,
                     .views = views,
                     .n_views = nv,
                     .plots = plots,
                     .n_plots = np};
  size_t len = 0;
  html = report_html(&in, &len);
  FILE *f = html ? fopen(path, "w") : NULL;
  if (!f || fwrite(html, 1, len, f) != len) {
    snprintf(msg, msglen, "cannot write %s", path);
    if (f) fclose(f);
    goto out;
  }
  if (fclose(f) != 0) {
    snprintf(msg, msglen, "cannot write %s", path);
    goto out;
  }
  rc = 0;
out:
  for (int i = 0; i < nv; i++)
    free(views[i].png);
  for (int i = 0; i < np; i++)
    free(plots[i].png);
  free(html);
  api_scenario_free(sc);
  free(errs);
  free(scenario);
  free(result);
  return rc;
}
