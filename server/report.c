/* server/report.c - the run report page (see report.h). */
#include "server/report.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cjson/cJSON.h>
#include <nettle/base64.h>

#include "api/trajectory.h"
#include "render/chart.h"

/* ---- a growing text buffer ------------------------------------------------------ */

typedef struct sb {
  char *p;
  size_t n, cap;
  int oom;
} sb;

static void sb_put(sb *b, const char *s, size_t n) {
  if (b->oom) return;
  if (b->n + n + 1 > b->cap) {
    size_t cap = b->cap ? b->cap : 65536;
    while (cap < b->n + n + 1)
      cap *= 2;
    char *q = realloc(b->p, cap);
    if (!q) {
      b->oom = 1;
      return;
    }
    b->p = q;
    b->cap = cap;
  }
  memcpy(b->p + b->n, s, n);
  b->n += n;
  b->p[b->n] = 0;
}

static void sb_str(sb *b, const char *s) {
  sb_put(b, s, strlen(s));
}

/* HTML-escaped text. */
static void sb_esc(sb *b, const char *s) {
  for (; s && *s; s++) {
    switch (*s) {
    case '<':
      sb_str(b, "&lt;");
      break;
    case '>':
      sb_str(b, "&gt;");
      break;
    case '&':
      sb_str(b, "&amp;");
      break;
    case '"':
      sb_str(b, "&quot;");
      break;
    default:
      sb_put(b, s, 1);
    }
  }
}

static void sb_png(sb *b, const report_png *p) {
  sb_str(b, "<figure><img alt=\"");
  sb_esc(b, p->title);
  sb_str(b, "\" src=\"data:image/png;base64,");
  size_t n = BASE64_ENCODE_RAW_LENGTH(p->len);
  char *t = malloc(n + 1);
  if (!t) {
    b->oom = 1;
    return;
  }
  base64_encode_raw(t, p->len, p->png);
  sb_put(b, t, n);
  free(t);
  sb_str(b, "\"><figcaption>");
  sb_esc(b, p->title);
  sb_str(b, "</figcaption></figure>\n");
}

/* ---- numbers from the result ---------------------------------------------------- */

static const cJSON *at(const cJSON *o, const char *a, const char *b) {
  const cJSON *x = cJSON_GetObjectItemCaseSensitive(o, a);
  return b ? cJSON_GetObjectItemCaseSensitive(x, b) : x;
}

static int num(const cJSON *x, double *v) {
  if (!cJSON_IsNumber(x)) return 0;
  *v = x->valuedouble;
  return 1;
}

/* A value with 4 significant digits and its unit, kN for forces over 10 kN. */
static void fmt_val(char *out, size_t n, double v, const char *unit) {
  if (strcmp(unit, "N") == 0 && fabs(v) >= 1e4)
    snprintf(out, n, "%.4g kN", v / 1000.0);
  else
    snprintf(out, n, "%.4g %s", v, unit);
}

static void kpi(sb *b, const char *label, const char *value, const char *note) {
  sb_str(b, "<tr><th>");
  sb_esc(b, label);
  sb_str(b, "</th><td>");
  sb_esc(b, value);
  sb_str(b, "</td><td class=note>");
  sb_esc(b, note ? note : "");
  sb_str(b, "</td></tr>\n");
}

static void kpis(sb *b, const cJSON *res) {
  char v[160], l[200], nt[200];
  double x, y = NAN;
  sb_str(b, "<h2>Key figures</h2><table class=kpi>\n");
  const cJSON *run = at(res, "run", NULL);
  if (num(at(run, "real_time_factor", NULL), &x)) {
    snprintf(v, sizeof v, "%.3g x", x);
    double w = 0, dt = 0;
    num(at(run, "wall_s", NULL), &w);
    num(at(run, "dt_s", NULL), &dt);
    snprintf(nt, sizeof nt, "wall %.3g s, dt %.3g s", w, dt);
    kpi(b, "real-time factor", v, nt);
  }
  const cJSON *ctl = at(res, "control", NULL);
  if (cJSON_IsFalse(at(ctl, "enabled", NULL))) ctl = NULL; /* a passive system */
  if (num(at(ctl, "E_max_m", NULL), &x)) {
    snprintf(v, sizeof v, "%.4g cm", 100.0 * x);
    kpi(b, "E max (focal-plane error)", v, "seed 000 Table 3");
  }
  if (num(at(ctl, "P_max_W", NULL), &x)) {
    fmt_val(v, sizeof v, x, "W");
    kpi(b, "P max (winch power)", v, NULL);
  }
  const cJSON *lines = at(at(res, "extremes", NULL), "lines", NULL);
  const cJSON *safety = at(at(res, "safety", NULL), "lines", NULL); /* issue 20: optional */
  const cJSON *ln;
  cJSON_ArrayForEach(ln, lines) {
    if (!num(at(ln, "max_N", NULL), &x)) continue;
    const cJSON *end = at(ln, "end", NULL);
    char ch[200];
    snprintf(ch, sizeof ch, "%s.tension_%s", ln->string,
             cJSON_IsString(end) ? end->valuestring : "b");
    fmt_val(v, sizeof v, x, "N");
    nt[0] = 0;
    size_t k = 0;
    if (num(at(ln, "t_max_s", NULL), &y))
      k += (size_t)snprintf(nt + k, sizeof nt - k, "at t = %.4g s", y);
    if (num(at(ln, "p99_N", NULL), &y) && k < sizeof nt) {
      char p[64];
      fmt_val(p, sizeof p, y, "N");
      k += (size_t)snprintf(nt + k, sizeof nt - k, "; p99 %s", p);
    }
    if (num(at(at(at(res, "channels", NULL), ch, NULL), "mean", NULL), &y) && k < sizeof nt) {
      char p[64];
      fmt_val(p, sizeof p, y, "N");
      k += (size_t)snprintf(nt + k, sizeof nt - k, "; mean %s", p);
    }
    if (num(at(at(safety, ln->string, NULL), "min_factor_of_safety", NULL), &y) && k < sizeof nt)
      snprintf(nt + k, sizeof nt - k, "; factor of safety %.3g", y);
    snprintf(l, sizeof l, "%s max tension", ln->string);
    kpi(b, l, v, nt);
  }
  /* moving points: excursion; bodies: attitude std */
  const cJSON *chs = at(res, "channels", NULL), *c;
  cJSON_ArrayForEach(c, chs) {
    size_t n = strlen(c->string);
    if (n < 3 || strcmp(c->string + n - 2, ".x") != 0 ||
        strchr(c->string, '.') != c->string + n - 2)
      continue;
    char p[128], cy[140], cz[140];
    snprintf(p, sizeof p, "%.*s", (int)(n - 2), c->string);
    snprintf(cy, sizeof cy, "%s.y", p);
    snprintf(cz, sizeof cz, "%s.z", p);
    double ex[3], lo, hi;
    const cJSON *a3[3] = {c, at(chs, cy, NULL), at(chs, cz, NULL)};
    int ok = 1;
    for (int j = 0; j < 3; j++)
      ok = ok && num(at(a3[j], "min", NULL), &lo) && num(at(a3[j], "max", NULL), &hi) &&
           ((ex[j] = hi - lo), 1);
    if (!ok || fmax(ex[0], fmax(ex[1], ex[2])) <= 0) continue;
    snprintf(v, sizeof v, "%.3g / %.3g / %.3g m", ex[0], ex[1], ex[2]);
    snprintf(l, sizeof l, "%s excursion", p);
    kpi(b, l, v, "x / y / z range (max - min)");
    double s[3];
    static const char *const att[3] = {"phi_deg", "theta_deg", "psi_deg"};
    ok = 1;
    for (int j = 0; j < 3; j++) {
      char an[160];
      snprintf(an, sizeof an, "%s.%s", p, att[j]);
      ok = ok && num(at(at(chs, an, NULL), "std", NULL), &s[j]);
    }
    if (ok) {
      snprintf(v, sizeof v, "%.3g / %.3g / %.3g deg", s[0], s[1], s[2]);
      snprintf(l, sizeof l, "%s attitude std", p);
      kpi(b, l, v, "roll / pitch / heading");
    }
  }
  const cJSON *mr;
  cJSON_ArrayForEach(mr, at(res, "motion_reduction", NULL)) {
    if (!num(at(mr, "x_percent", NULL), &x)) continue;
    num(at(mr, "y_percent", NULL), &y);
    snprintf(v, sizeof v, "%.3g %% / %.3g %%", x, y);
    snprintf(l, sizeof l, "motion reduction %s", mr->string);
    kpi(b, l, v, "x / y, seed 001 Table 3");
  }
  sb_str(b, "</table>\n");
}

static void warnings(sb *b, const cJSON *res) {
  const cJSON *w = at(res, "warnings", NULL), *it;
  if (cJSON_GetArraySize(w) == 0) return;
  sb_str(b, "<h2>Warnings</h2><ul class=warn>\n");
  cJSON_ArrayForEach(it, w) {
    sb_str(b, "<li>");
    if (cJSON_IsString(it)) {
      sb_esc(b, it->valuestring);
    } else {
      const cJSON *code = at(it, "code", NULL), *msg = at(it, "message", NULL);
      if (cJSON_IsString(code)) {
        sb_str(b, "<b>");
        sb_esc(b, code->valuestring);
        sb_str(b, "</b>: ");
      }
      if (cJSON_IsString(msg)) sb_esc(b, msg->valuestring);
    }
    sb_str(b, "</li>\n");
  }
  sb_str(b, "</ul>\n");
}

static void error_card(sb *b, const char *error) {
  cJSON *e = error ? cJSON_Parse(error) : NULL;
  if (!e) return;
  sb_str(b, "<h2>Error</h2><table class=kpi>\n");
  static const char *const keys[] = {"code", "where", "t_s", "message", "hint"};
  for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
    const cJSON *x = at(e, keys[i], NULL);
    char v[64];
    if (cJSON_IsNumber(x)) snprintf(v, sizeof v, "%.6g", x->valuedouble);
    if (cJSON_IsString(x) || cJSON_IsNumber(x))
      kpi(b, keys[i], cJSON_IsString(x) ? x->valuestring : v, NULL);
  }
  sb_str(b, "</table>\n");
  cJSON_Delete(e);
}

static const char css[] =
    "body{font:14px/1.4 'DejaVu Sans',Helvetica,Arial,sans-serif;color:#1b2430;max-width:"
    "1000px;margin:24px auto;padding:0 16px}h1{font-size:22px;margin:0 0 4px}h2{font-size:"
    "17px;border-bottom:1px solid #ccd;margin:22px 0 8px;padding-bottom:3px}table{border-"
    "collapse:collapse;width:100%}th,td{text-align:left;padding:3px 8px;border-bottom:1px "
    "solid #eef;vertical-align:top}th{width:30%;font-weight:600}td.note{color:#556;font-size:"
    "12px}.meta td,.meta th{font-size:13px}.warn li{color:#8a4b00}figure{margin:10px 0;"
    "break-inside:avoid;page-break-inside:avoid}figure img{width:100%;border:1px solid #dde}"
    "figcaption{font-size:12px;color:#556}pre{font:11px/1.3 'DejaVu Sans Mono',monospace;"
    "background:#f5f6f8;padding:8px;white-space:pre-wrap;word-break:break-all}.lab{display:"
    "inline-block;background:#e8eef8;border-radius:3px;padding:0 6px;margin:0 4px 2px 0;"
    "font-size:12px}@media print{body{margin:0;max-width:none}h2{break-after:avoid}}";

char *report_html(const report_input *in, size_t *len) {
  sb b = {0};
  cJSON *res = in->result ? cJSON_Parse(in->result) : NULL;
  sb_str(&b, "<!DOCTYPE html>\n<html lang=en><head><meta charset=utf-8><title>");
  sb_esc(&b, in->name);
  sb_str(&b, " - aerotether run report</title><style>");
  sb_str(&b, css);
  sb_str(&b, "</style></head><body>\n<h1>");
  sb_esc(&b, in->name);
  sb_str(&b, "</h1>\n<table class=meta>\n");
  if (in->id) kpi(&b, "run", in->id, NULL);
  kpi(&b, "status", in->status ? in->status : "succeeded", NULL);
  if (in->created) kpi(&b, "created", in->created, NULL);
  if (in->finished) kpi(&b, "finished", in->finished, NULL);
  const cJSON *prov = at(res, "provenance", NULL);
  const cJSON *ver = at(prov, "version", NULL), *hash = at(prov, "scenario_hash", NULL);
  double seed;
  if (cJSON_IsString(ver)) kpi(&b, "aerotether version", ver->valuestring, NULL);
  if (cJSON_IsString(hash)) kpi(&b, "scenario hash", hash->valuestring, NULL);
  if (num(at(prov, "seed", NULL), &seed)) {
    char v[32];
    snprintf(v, sizeof v, "%.0f", seed);
    kpi(&b, "seed", v, NULL);
  }
  cJSON *labels = in->labels ? cJSON_Parse(in->labels) : NULL;
  if (cJSON_GetArraySize(labels) > 0) {
    sb_str(&b, "<tr><th>labels</th><td colspan=2>");
    const cJSON *l;
    cJSON_ArrayForEach(l, labels) {
      sb_str(&b, "<span class=lab>");
      sb_esc(&b, l->string);
      sb_str(&b, ": ");
      sb_esc(&b, cJSON_IsString(l) ? l->valuestring : "");
      sb_str(&b, "</span>");
    }
    sb_str(&b, "</td></tr>\n");
  }
  cJSON_Delete(labels);
  if (in->note && *in->note) kpi(&b, "note", in->note, NULL);
  sb_str(&b, "</table>\n");
  if (res) {
    kpis(&b, res);
    warnings(&b, res);
  }
  error_card(&b, in->error);
  if (in->n_views) sb_str(&b, "<h2>Views at the end of the run</h2>\n");
  for (int i = 0; i < in->n_views; i++)
    sb_png(&b, &in->views[i]);
  if (in->n_plots) sb_str(&b, "<h2>Time histories</h2>\n");
  for (int i = 0; i < in->n_plots; i++)
    sb_png(&b, &in->plots[i]);
  sb_str(&b, "<h2>Scenario (as submitted)</h2>\n<pre>");
  sb_esc(&b, in->scenario);
  sb_str(&b, "</pre>\n<p class=note>Generated by aerotether");
  if (cJSON_IsString(ver)) {
    sb_str(&b, " ");
    sb_esc(&b, ver->valuestring);
  }
  sb_str(&b, ". Angles in degrees, every other quantity in SI units.</p>\n</body></html>\n");
  cJSON_Delete(res);
  if (b.oom) {
    free(b.p);
    return NULL;
  }
  *len = b.n;
  return b.p;
}

/* ---- plots ---------------------------------------------------------------------- */

#define BUCKETS 300

typedef struct series {
  int col;
  char title[160], yname[96];
  double lo[BUCKETS], hi[BUCKETS], sum[BUCKETS];
  long cnt[BUCKETS];
} series;

/* The channels to plot: every line's larger end tension (from the extremes), the aerostat's
 * (or the highest moving point's) height, the control error. */
static int pick(api_traj_reader *r, const cJSON *res, series *s, int max) {
  int n = 0;
  const cJSON *ln;
  cJSON_ArrayForEach(ln, at(at(res, "extremes", NULL), "lines", NULL)) {
    if (n == max) break;
    const cJSON *end = at(ln, "end", NULL);
    char ch[200];
    snprintf(ch, sizeof ch, "%s.tension_%s", ln->string,
             cJSON_IsString(end) ? end->valuestring : "b");
    int col = api_traj_find(r, ch);
    if (col < 0) continue;
    s[n].col = col;
    snprintf(s[n].title, sizeof s[n].title, "Tension of line '%.60s' at end %s (min-max band)",
             ln->string, cJSON_IsString(end) ? end->valuestring : "b");
    snprintf(s[n].yname, sizeof s[n].yname, "tension (N)");
    n++;
  }
  const char *zname = NULL;
  double zbest = -INFINITY;
  const cJSON *c;
  cJSON_ArrayForEach(c, at(res, "channels", NULL)) {
    size_t k = strlen(c->string);
    double mean, lo, hi;
    if (k < 3 || strcmp(c->string + k - 2, ".z") != 0 ||
        strchr(c->string, '.') != c->string + k - 2)
      continue;
    if (!num(at(c, "mean", NULL), &mean) || !num(at(c, "min", NULL), &lo) ||
        !num(at(c, "max", NULL), &hi) || hi <= lo)
      continue;
    int named = strncmp(c->string, "aerostat.", 9) == 0;
    if (named) mean = INFINITY;
    if (mean > zbest) {
      zbest = mean;
      zname = c->string;
    }
  }
  if (zname && n < max && (s[n].col = api_traj_find(r, zname)) >= 0) {
    snprintf(s[n].title, sizeof s[n].title, "Height of %.*s (min-max band)",
             (int)(strlen(zname) - 2), zname);
    snprintf(s[n].yname, sizeof s[n].yname, "z (m)");
    n++;
  }
  int controlled = !cJSON_IsFalse(at(at(res, "control", NULL), "enabled", NULL));
  if (controlled && n < max && (s[n].col = api_traj_find(r, "control.error")) >= 0) {
    snprintf(s[n].title, sizeof s[n].title, "Control error of the receiver (min-max band)");
    snprintf(s[n].yname, sizeof s[n].yname, "E (m)");
    n++;
  }
  return n;
}

int report_plots(const char *csv_path, const char *result_json, report_png *out, int max) {
  double t0 = 0, t1 = 0;
  if (api_traj_first_time(csv_path, &t0) != 1 || api_traj_last_time(csv_path, &t1) != 1 ||
      !(t1 > t0))
    return 0;
  cJSON *res = result_json ? cJSON_Parse(result_json) : NULL;
  api_traj_reader *r = NULL;
  if (api_traj_open(csv_path, &r) != API_TRAJ_OK) {
    cJSON_Delete(res);
    return -1;
  }
  if (max > REPORT_MAX_PLOTS) max = REPORT_MAX_PLOTS;
  series *s = calloc((size_t)REPORT_MAX_PLOTS, sizeof *s);
  int ns = s ? pick(r, res, s, max) : 0;
  cJSON_Delete(res);
  for (int i = 0; i < ns; i++)
    for (int k = 0; k < BUCKETS; k++) {
      s[i].lo[k] = INFINITY;
      s[i].hi[k] = -INFINITY;
    }
  int rc;
  while (ns > 0 && (rc = api_traj_next(r)) != 0) {
    if (rc < 0) continue;
    double t = api_traj_value(r, 0, 0);
    int k = (int)((t - t0) / (t1 - t0) * BUCKETS);
    if (k < 0 || k >= BUCKETS) k = k < 0 ? 0 : BUCKETS - 1;
    for (int i = 0; i < ns; i++) {
      double v = api_traj_value(r, 0, s[i].col);
      if (!isfinite(v)) continue;
      s[i].lo[k] = fmin(s[i].lo[k], v);
      s[i].hi[k] = fmax(s[i].hi[k], v);
      s[i].sum[k] += v;
      s[i].cnt[k]++;
    }
  }
  api_traj_close(r);
  int n = 0;
  double *x = malloc(BUCKETS * sizeof *x), *y = malloc(BUCKETS * sizeof *y);
  double *lo = malloc(BUCKETS * sizeof *lo), *hi = malloc(BUCKETS * sizeof *hi);
  for (int i = 0; i < ns && x && y && lo && hi; i++) {
    int m = 0;
    for (int k = 0; k < BUCKETS; k++) {
      if (!s[i].cnt[k]) continue;
      x[m] = t0 + (k + 0.5) * (t1 - t0) / BUCKETS;
      y[m] = s[i].sum[k] / (double)s[i].cnt[k];
      lo[m] = s[i].lo[k];
      hi[m] = s[i].hi[k];
      m++;
    }
    if (m < 2) continue;
    char err[128];
    report_png *p = &out[n];
    memset(p, 0, sizeof *p);
    snprintf(p->title, sizeof p->title, "%s", s[i].title);
    if (chart_line(x, y, lo, hi, m, "t (s)", s[i].yname, s[i].title, &p->png, &p->len, err,
                   sizeof err) == 0)
      n++;
  }
  free(x);
  free(y);
  free(lo);
  free(hi);
  free(s);
  return n;
}
