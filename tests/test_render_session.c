/* tests/test_render_session.c - the pictures show the run that ran (issue 12).
 *
 * For lar-spherical (three winch-controlled tethers), the slew example (a closed-loop
 * slew: one tether pays out while two reel in) and the tcom365 harness example (a 6-DOF
 * hull on a harness), the same scenario and time t are rendered
 *   (a) by the service: the run submitted to the in-process server, then
 *       GET /v1/runs/{id}/render/{view}.png?t=T,
 *   (b) by `aerotether render SCENARIO.json --t T` (the live path: the run's session),
 *   (c) by `aerotether render --from DIR --t T` on the run's own files,
 * and the three PNGs must be the same bytes. The state drawn (rrun_live and
 * rrun_recorded, the functions behind (b), (c) and (a)) must carry, element by element,
 * the tensions of the run's own trajectory CSV at that row (1e-9 relative) and the same
 * aerostat position; and those tensions must differ from what the old renderer drew
 * (EA strain at the defined lengths) for the winch lines, so the test would catch it. */
#define _DEFAULT_SOURCE /* mkdtemp under -std=c11 */
#include "tests/support.h"

#include <curl/curl.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cjson/cJSON.h>

#include "api/provenance.h"
#include "api/scenario.h"
#include "render/scene.h"
#include "render/render.h"
#include "server/render_cli.h"
#include "server/render_run.h"
#include "server/serve.h"
#include "sim/line.h"
#include "tests/http_client.h"

const char *__lsan_default_suppressions(void);
const char *__lsan_default_suppressions(void) {
  return "leak:libOSMesa.so\n";
}

typedef struct fixture {
  test_server *t; /* tests/http_client.h */
  char *dir;      /* its data directory */
  render_ctx *ctx;
} fixture;

static int setup(void **state) {
  fixture *f = calloc(1, sizeof *f);
  server_config cfg = test_server_config();
  cfg.workers = 2;
  cfg.render_threads = 1;
  f->t = test_server_start("rsess", &cfg);
  f->dir = f->t->dir;
  char err[256] = "";
  f->ctx = render_ctx_create(1280, 720, err, sizeof err);
  if (!f->ctx) print_error("render_ctx_create: %s\n", err);
  assert_non_null(f->ctx);
  *state = f;
  return 0;
}

static int teardown(void **state) {
  fixture *f = *state;
  render_ctx_free(f->ctx);
  test_server_stop(f->t);
  free(f);
  return 0;
}

static void write_file(const char *path, const char *text, size_t len) {
  FILE *f = fopen(path, "wb");
  assert_non_null(f);
  assert_int_equal(fwrite(text, 1, len, f), len);
  assert_int_equal(fclose(f), 0);
}

static int cli(int argc, const char *const *args) {
  char *argv[32];
  for (int i = 0; i < argc; i++)
    argv[i] = (char *)(uintptr_t)args[i];
  argv[argc] = NULL;
  return render_cli_main(argc, argv);
}

/* The row of a CSV text with the largest t <= cutoff: its column values by name. */
typedef struct csv_row {
  int n;
  char **names;
  double *v;
} csv_row;

static void csv_row_at(const char *text, double cutoff, csv_row *out) {
  const char *nl = strchr(text, '\n');
  assert_non_null(nl);
  char *hdr = strndup(text, (size_t)(nl - text));
  out->n = 1;
  for (char *p = hdr; *p; p++)
    out->n += *p == ',';
  out->names = calloc((size_t)out->n, sizeof *out->names);
  out->v = calloc((size_t)out->n, sizeof *out->v);
  int k = 0;
  out->names[k++] = hdr;
  for (char *p = hdr; *p; p++)
    if (*p == ',') {
      *p = 0;
      out->names[k++] = p + 1;
    }
  int found = 0;
  for (const char *line = nl + 1; *line;) {
    char *end;
    double t = strtod(line, &end);
    if (t > cutoff) break;
    const char *p = line;
    for (int c = 0; c < out->n; c++) {
      out->v[c] = strtod(p, &end);
      p = end + (*end == ',');
    }
    found = 1;
    const char *next = strchr(line, '\n');
    if (!next) break;
    line = next + 1;
  }
  assert_true(found);
}

static double csv_get(const csv_row *r, const char *name) {
  for (int c = 0; c < r->n; c++)
    if (strcmp(r->names[c], name) == 0) return r->v[c];
  print_error("the run's CSV has no column %s\n", name);
  fail();
  return NAN;
}

static void csv_row_free(csv_row *r) {
  free(r->names ? r->names[0] : NULL);
  free(r->names);
  free(r->v);
}

/* Asserts drawn holds the CSV row's element tensions and aerostat position. */
static void assert_drawn_is_row(const api_scenario *sc, const sim_model *m, const rrun_drawn *d,
                                const csv_row *row, const char *what) {
  (void)sc;
  assert_int_equal(d->source, RENDER_TENSION_RECORDED);
  assert_true(d->t_s == row->v[0]);
  assert_int_equal(d->n_elements, m->n_elements);
  for (int l = 0; l < m->n_lines; l++)
    for (int i = 0; i < m->lines[l].n_elements; i++) {
      char name[160];
      snprintf(name, sizeof name, "%s.e%d.tension", m->lines[l].name, i + 1);
      double want = csv_get(row, name), got = d->tension[m->line_elem0[l] + i];
      if (fabs(got - want) > 1e-9 * fabs(want))
        print_error("%s: %s drawn %.17g N, the run %.17g N\n", what, name, got, want);
      assert_true(fabs(got - want) <= 1e-9 * fabs(want));
    }
  assert_int_equal(d->has_aerostat, 1);
  int ia = -1;
  for (int i = 0; i < m->n_points && ia < 0; i++)
    if (m->points[i].is_aerostat) ia = i;
  for (int j = 0; j < 3; j++) {
    char name[160];
    snprintf(name, sizeof name, "%s.%c", m->points[ia].name, "xyz"[j]);
    assert_true(d->aerostat[j] == csv_get(row, name));
  }
}

/* One example: (a) == (b) == (c) bytes; the drawn state is the CSV's row. Returns the
 * largest relative difference between the drawn winch-line tensions and the old
 * renderer's (defined lengths). */
static double check_example(fixture *f, const char *path, double duration_s, double t,
                            const char *view) {
  cJSON *doc = support_load_json(path);
  cJSON *sim = cJSON_GetObjectItemCaseSensitive(doc, "simulation");
  cJSON_SetNumberValue(cJSON_GetObjectItemCaseSensitive(sim, "duration_s"), duration_s);
  char *text = cJSON_PrintUnformatted(doc);
  api_scenario *sc = support_parse_doc(doc);
  cJSON_Delete(doc);
  sim_model *m = NULL;
  sim_error err;
  memset(&err, 0, sizeof err);
  assert_int_equal(sim_model_create(&sc->system, &m, &err), 0);

  /* (a) the service */
  char id[64];
  submit(text, id);
  assert_true(wait_status(id, "succeeded", 120) >= 0);
  char url[256];
  snprintf(url, sizeof url, "/v1/runs/%s/render/%s.png?t=%g", id, view, t);
  resp ra = get(url);
  if (ra.code != 200) print_error("%s: %ld %s\n", url, ra.code, ra.body);
  assert_int_equal(ra.code, 200);
  snprintf(url, sizeof url, "/v1/runs/%s/trajectory?format=csv", id);
  resp rt = get(url);
  assert_int_equal(rt.code, 200);
  /* provenance: the run record's hash is SHA-256 of the bytes submitted; every response
     names the version */
  char want_hash[API_HASH_LEN], ver[128];
  api_scenario_hash(text, strlen(text), want_hash);
  assert_string_equal(sc->hash, want_hash);
  assert_int_equal(resp_header(&ra, "X-Aerotether-Version", ver, sizeof ver), 0);
  assert_string_equal(ver, api_version());
  snprintf(url, sizeof url, "/v1/runs/%s", id);
  resp rr = get(url);
  assert_non_null(strstr(rr.body, want_hash));
  resp_free(&rr);

  /* (b) the live CLI */
  char dir[160], spath[200], out_b[200], out_c[200];
  snprintf(dir, sizeof dir, "%s/cli-%s", f->dir, id);
  assert_int_equal(mkdir(dir, 0755), 0);
  snprintf(spath, sizeof spath, "%s/scenario.json", dir);
  snprintf(out_b, sizeof out_b, "%s/live.png", dir);
  snprintf(out_c, sizeof out_c, "%s/from.png", dir);
  write_file(spath, text, strlen(text));
  char ts[32];
  snprintf(ts, sizeof ts, "%g", t);
  const char *live_args[] = {"render", spath, "--view", view, "--t", ts, "-o", out_b};
  assert_int_equal(cli(8, live_args), 0);
  /* (c) --from the run's files: its scenario and its own trajectory CSV */
  char cpath[200];
  snprintf(cpath, sizeof cpath, "%s/trajectory.csv", dir);
  write_file(cpath, rt.body, rt.len);
  const char *from_args[] = {"render", "--from", dir, "--view", view, "--t", ts, "-o", out_c};
  assert_int_equal(cli(9, from_args), 0);
  size_t lb = 0, lc = 0;
  char *pb = support_read_file(out_b, &lb), *pc = support_read_file(out_c, &lc);
  assert_non_null(pb);
  assert_non_null(pc);
  if (lb != ra.len || memcmp(pb, ra.body, lb) != 0)
    print_error("%s: the CLI's picture (%zu bytes) differs from the service's (%zu)\n", path, lb,
                ra.len);
  assert_int_equal(lb, ra.len);
  assert_memory_equal(pb, ra.body, lb);
  assert_int_equal(lc, ra.len);
  assert_memory_equal(pc, ra.body, lc);

  /* the state drawn is the run's row at t */
  csv_row row;
  memset(&row, 0, sizeof row);
  double cutoff = t + rrun_half_sample(sc);
  csv_row_at(rt.body, cutoff, &row);
  rhttp_params p;
  memset(&p, 0, sizeof p);
  p.view = render_view_find(view);
  p.width = 1280;
  p.height = 720;
  p.has_t = 1;
  p.t_s = t;
  unsigned char *png = NULL;
  size_t len = 0;
  char msg[256];
  rrun_drawn dl, dr;
  memset(&dl, 0, sizeof dl);
  memset(&dr, 0, sizeof dr);
  assert_int_equal(rrun_live(f->ctx, sc, &p, cutoff, &png, &len, &dl, &err, msg, sizeof msg), 0);
  /* the footer: version, the scenario's hash, its seed */
  char footer[256];
  snprintf(footer, sizeof footer, "aerotether %s \xc2\xb7 scenario %.19s \xc2\xb7 seed %llu",
           api_version(), want_hash, sc->seed);
  const render_scene *scn = render_last_scene(f->ctx);
  int has_footer = 0;
  for (int i = 0; i < scn->n_labels; i++)
    has_footer |= strcmp(scn->labels[i].s, footer) == 0;
  if (!has_footer) print_error("no footer '%s' in the picture\n", footer);
  assert_true(has_footer);
  assert_int_equal(len, ra.len);
  assert_memory_equal(png, ra.body, len);
  free(png);
  char served[200];
  snprintf(served, sizeof served, "%s/runs/%s.csv", f->dir, id); /* what the service reads */
  assert_int_equal(rrun_recorded(f->ctx, sc, served, &p, cutoff, &png, &len, &dr, msg, sizeof msg),
                   0);
  free(png);
  assert_drawn_is_row(sc, m, &dl, &row, "live");
  assert_drawn_is_row(sc, m, &dr, &row, "recorded");

  /* the old renderer: EA strain at the defined lengths, from the same positions */
  double *pos = calloc(3 * (size_t)m->n_nodes, sizeof(double));
  double *old = calloc((size_t)m->n_elements, sizeof(double));
  for (int i = 0; i < m->n_nodes; i++) {
    char name[200];
    int pt = -1;
    for (int q = 0; q < m->n_points; q++)
      if (m->point_node[q] == i) pt = q;
    for (int j = 0; j < 3; j++) {
      if (pt >= 0) {
        snprintf(name, sizeof name, "%s.%c", m->points[pt].name, "xyz"[j]);
        pos[3 * i + j] = csv_get(&row, name);
      }
    }
  }
  /* interior nodes: from the live state's own element list (positions by channel name) */
  sim_channels *ch = sim_channels_create(m);
  for (int k = 0; k < ch->n; k++)
    if (ch->ch[k].kind == SIM_CH_NODE_POS)
      pos[3 * ch->ch[k].index + ch->ch[k].comp] = csv_get(&row, ch->ch[k].name);
  sim_channels_free(ch);
  sim_line_element_tensions(m, NULL, pos, NULL, old);
  double worst = 0.0;
  for (int w = 0; sc->has_control && w < sc->control.n_winches; w++) {
    int l = sc->control.winches[w].line;
    for (int e = m->line_elem0[l]; e < m->line_elem0[l] + m->lines[l].n_elements; e++)
      worst = fmax(worst, fabs(old[e] - dl.tension[e]) / fmax(dl.tension[e], 1.0));
  }
  print_message("      %s t = %g s: aerostat z %.2f m; drawn = the run's tensions; the old "
                "renderer was off by up to %.0f%% on the winch lines\n",
                path, t, dl.aerostat[2], 100.0 * worst);
  free(pos);
  free(old);
  rrun_drawn_free(&dl);
  rrun_drawn_free(&dr);
  csv_row_free(&row);
  free(pb);
  free(pc);
  resp_free(&ra);
  resp_free(&rt);
  sim_model_free(m);
  api_scenario_free(sc);
  free(text);
  return worst;
}

static void test_lar_spherical(void **state) {
  double worst = check_example(*state, "api/examples/lar-spherical.json", 300, 300, "system");
  assert_true(worst > 0.3); /* 37 kN drawn where the run had 22 kN */
}

static void test_slew(void **state) {
  double worst = check_example(*state, "api/examples/lar-spherical-slew.json", 100, 80, "error");
  assert_true(worst > 0.5); /* one tether at MN, two slack */
}

/* /healthz names the version, as the header does. */
static void test_healthz_version(void **state) {
  (void)state;
  resp r = get("/healthz");
  assert_int_equal(r.code, 200);
  char want[160], ver[128];
  snprintf(want, sizeof want, "\"version\":\"%s\"", api_version());
  assert_non_null(strstr(r.body, want));
  assert_int_equal(resp_header(&r, "X-Aerotether-Version", ver, sizeof ver), 0);
  assert_string_equal(ver, api_version());
  resp_free(&r);
}

static void test_harness(void **state) {
  check_example(*state, "api/examples/tcom365-harness.json", 60, 45, "attitude");
}

int main(void) {
  curl_global_init(CURL_GLOBAL_DEFAULT);
  signal(SIGPIPE, SIG_IGN);
  const struct CMUnitTest tests[] = {
      cmocka_unit_test_setup_teardown(test_lar_spherical, setup, teardown),
      cmocka_unit_test_setup_teardown(test_slew, setup, teardown),
      cmocka_unit_test_setup_teardown(test_harness, setup, teardown),
      cmocka_unit_test_setup_teardown(test_healthz_version, setup, teardown),
  };
  int rc = cmocka_run_group_tests(tests, NULL, NULL);
  curl_global_cleanup();
  return rc;
}
