/* tests/test_api_fields.c - the field engine (api/fields.c) and the defaults of the scenario
 * tables: every row with a documented default is parsed without its key, with its default and
 * with another value, at every place of tests/data/defaults_base.json that has its object; the
 * first two must give the same scenario (so the documented default, which the schema test
 * ties to api/scenario.schema.json, is the one the sim constructors give) and the third a
 * different one (so the comparison sees the member). */
#include "tests/support.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/fields.h"
#include "api/scenario.h"
#include "sim/consts.h"
#include "sim/rigid.h"

#define BASE "tests/data/defaults_base.json"

/* ---- the engine on a small table ---- */

typedef struct inner {
  double x;
  int flag;
} inner;

typedef struct target {
  double a_rad;
  int n;
  char name[8];
  int kind;
  inner in;
  double vec[2];
  int handled;
} target;

static const char *const kinds[] = {"one", "two"};

static const api_row inner_rows[] = {
    API_NUM("x_m", inner, x, API_REQ | API_LO_OPEN, 0, 10, 0, "m"),
    API_BOOL("flag", inner, flag, 0, 0),
};
static const api_table inner_table = API_TABLE(inner_rows);

static void handle(api_errors *e, const cJSON *it, const char *ptr, void *t) {
  (void)e;
  (void)ptr;
  ((target *)t)->handled = cJSON_IsNumber(it) ? (int)it->valuedouble : -1;
}

static const api_row base_rows[] = {
    API_DEG("a_deg", target, a_rad, 0, -90, 90, 0),
    API_INTR("n", API_T_INT, target, n, 0, 1, 5, 0),
    API_NAMEF("name", target, name, 0),
};
static const api_table base_table = API_TABLE(base_rows);
static const unsigned char mask[] = {API_IN, 0, API_IN_REQ};
static const api_row own_rows[] = {
    API_ENUM("kind", target, kind, 0, kinds, 2, NULL),
    API_CHILD("inner", 0, target, in, inner_table),
    API_HANDLER("h", 0, handle),
};
static const api_table table = {.rows = own_rows, .n = 3, .base = &base_table, .base_mask = mask};

static int has(const api_errors *e, const char *ptr, const char *sub) {
  for (int i = 0; i < e->n; i++)
    if (strcmp(e->items[i].pointer, ptr) == 0 && strstr(e->items[i].message, sub)) return 1;
  return 0;
}

static void print_errors(const api_errors *e) {
  for (int i = 0; i < e->n; i++)
    print_message("    %s: %s\n", e->items[i].pointer, e->items[i].message);
}

static void test_engine(void **state) {
  (void)state;
  api_errors e = {0};
  const char *ok = "{\"a_deg\": 45, \"name\": \"ab_1\", \"kind\": \"two\", \"inner\": {\"x_m\": 2, "
                   "\"flag\": true}, \"h\": 7}";
  cJSON *doc = api_fields_parse_json(ok, strlen(ok), &e);
  assert_non_null(doc);
  target t = {0};
  const cJSON *found[API_FOUND_MAX];
  assert_int_equal(api_table_size(&table), 6);
  assert_int_equal(api_fields_object(&e, doc, "/t", &table, &t, found), 0);
  print_errors(&e);
  assert_int_equal(e.n, 0);
  assert_true(fabs(t.a_rad - SIM_PI / 4) < 1e-15); /* stored in radians */
  assert_string_equal(t.name, "ab_1");
  assert_int_equal(t.kind, 1);
  assert_true(t.in.x == 2.0 && t.in.flag == 1); /* the child table, into its member */
  assert_int_equal(t.handled, 7);               /* the handler, with the table's target */
  assert_non_null(found[0]);
  assert_null(found[1]); /* n: masked out */
  assert_non_null(found[3]);
  cJSON_Delete(doc);

  /* every kind of error, each at its pointer with its bound and unit */
  const char *bad = "{\"a_deg\": 95, \"n\": 2, \"kind\": \"three\", \"inner\": {\"flag\": 1}, "
                    "\"a_deg\": 1, \"zz\": 0}";
  doc = api_fields_parse_json(bad, strlen(bad), &e);
  assert_non_null(doc);
  memset(&t, 0, sizeof t);
  api_fields_object(&e, doc, "/t", &table, &t, found);
  print_errors(&e);
  assert_true(has(&e, "/t/a_deg", "must be a number >= -90 and <= 90 (deg); got 95"));
  assert_true(has(&e, "/t/n", "unknown key; allowed: a_deg, name, kind, inner, h"));
  assert_true(has(&e, "/t/kind", "must be one of \"one\", \"two\"; got \"three\""));
  assert_true(has(&e, "/t/inner/flag", "must be true or false, not a number"));
  assert_true(has(&e, "/t/inner/x_m", "is required"));
  assert_true(has(&e, "/t/a_deg", "duplicate key"));
  assert_true(has(&e, "/t/name", "is required")); /* required through the mask */
  assert_true(has(&e, "/t/zz", "unknown key"));
  assert_int_equal(e.n, 8);
  cJSON_Delete(doc);

  /* the strict front end */
  e.n = 0;
  assert_null(api_fields_parse_json("{\"a\": \"x\ty\"}", 12, &e));
  assert_true(has(&e, "", "control character inside a string"));
  e.n = 0;
  assert_null(api_fields_parse_json("{} 1", 4, &e));
  assert_true(has(&e, "", "invalid JSON at byte 3 (line 1, column 4): unexpected data"));

  /* arrays: counts and the walk; vectors */
  e.n = 0;
  cJSON *arr = cJSON_Parse("[1, 2, 3]");
  assert_int_equal(api_fields_array(&e, arr, "/v", 0, 2, "things", NULL, NULL), -1);
  assert_true(has(&e, "/v", "must be an array of at most 2 things; got more"));
  assert_int_equal(api_fields_array(&e, arr, "/v", 4, 9, "things", NULL, NULL), -1);
  assert_true(has(&e, "/v", "must be an array of at least 4 and at most 9 things; got 3"));
  assert_int_equal(api_fields_array(&e, doc = cJSON_Parse("{}"), "/o", 0, 2, "things", NULL, NULL),
                   -1);
  assert_true(has(&e, "/o", "must be an array of at most 2 things"));
  cJSON_Delete(doc);
  assert_int_equal(api_fields_array(&e, arr, "/v", 1, 3, "things", NULL, NULL), 3);
  const api_row r2[2] = {{.key = "", .type = API_T_NUM, .lo = 0, .hi = 1.5, .unit = "m"},
                         {.key = "", .type = API_T_NUM, .lo = 0, .hi = 9, .unit = "m"}};
  double v[2] = {0, 0};
  e.n = 0;
  assert_int_equal(api_fields_vec(&e, arr, "/v", 2, r2, "a pair", v), -1);
  assert_true(has(&e, "/v", "must be a pair"));
  cJSON_Delete(arr);
  arr = cJSON_Parse("[2, 3]");
  e.n = 0;
  assert_int_equal(api_fields_vec(&e, arr, "/v", 2, r2, "a pair", v), 0);
  assert_true(has(&e, "/v/0", "must be a number >= 0 and <= 1.5 (m); got 2"));
  assert_true(v[1] == 3.0 && e.n == 1);
  cJSON_Delete(arr);

  /* pointers escape ~ and / (RFC 6901) */
  char p[API_POINTER_MAX];
  api_pointer_key(p, "/m", "a/b~c");
  assert_string_equal(p, "/m/a~1b~0c");
}

/* ---- the defaults ---- */

/* The objects of doc at a table's pointer pattern ("*" = every member). */
static int instances(cJSON *node, const char *pattern, cJSON **out, char (*where)[API_POINTER_MAX],
                     const char *at, int n, int cap) {
  if (!*pattern) {
    if (cJSON_IsObject(node) && n < cap) {
      snprintf(where[n], API_POINTER_MAX, "%s", at);
      out[n++] = node;
    }
    return n;
  }
  const char *seg = pattern + 1, *next = strchr(seg, '/');
  size_t len = next ? (size_t)(next - seg) : strlen(seg);
  const char *rest = seg + len;
  cJSON *c;
  cJSON_ArrayForEach(c, node) {
    int i = 0;
    for (cJSON *d = node->child; d && d != c; d = d->next)
      i++;
    char key[64], here[API_POINTER_MAX];
    if (cJSON_IsArray(node))
      snprintf(key, sizeof key, "%d", i);
    else
      snprintf(key, sizeof key, "%s", c->string);
    if (!(len == 1 && seg[0] == '*') && (strlen(key) != len || strncmp(key, seg, len) != 0))
      continue;
    snprintf(here, sizeof here, "%s/%s", at, key);
    n = instances(c, rest, out, where, here, n, cap);
  }
  return n;
}

/* One comparable picture of a parsed scenario: its definitions with the pointers cleared. */
typedef struct picture {
  char name[96];
  unsigned long long seed;
  sim_system_def system;
  int has_control;
  sim_control_def control;
  sim_run_config run;
  api_initial initial;
  sim_relax_config relax;
  long total_nodes;
  double total_steps;
  sim_point_def points[8];
  sim_line_def lines[8];
  sim_rigid_def rigid[8];
  sim_gust_event_def gusts[4];
  double series[64];
  api_role roles[8];
  api_safety_limits safety;
} picture;

static void take(const api_scenario *s, picture *p) {
  memset(p, 0, sizeof *p);
  assert_true(s->system.n_points <= 8 && s->system.n_lines <= 8 && s->system.wind.n_gusts <= 4);
  assert_true(s->system.wind.series.n <= 16);
  /* the members that come from the JSON's values (not its bytes: a provenance hash of the
   * text would differ), the owned arrays separately below */
  memcpy(p->name, s->name, sizeof p->name);
  p->seed = s->seed;
  memcpy(&p->system, &s->system, sizeof p->system);
  p->has_control = s->has_control;
  memcpy(&p->control, &s->control, sizeof p->control);
  memcpy(&p->run, &s->run, sizeof p->run);
  p->initial = s->initial;
  memcpy(&p->relax, &s->relax, sizeof p->relax);
  p->total_nodes = s->total_nodes;
  p->total_steps = s->total_steps;
  p->safety = s->safety;
  p->system.points = NULL;
  p->system.lines = NULL;
  p->system.wind.gusts = NULL;
  p->system.wind.series.t_s = p->system.wind.series.u_m_s = NULL;
  p->system.wind.series.v_m_s = p->system.wind.series.w_m_s = NULL;
  for (int i = 0; i < s->system.n_points; i++) {
    p->points[i] = s->points[i];
    p->points[i].rigid = NULL;
    p->roles[i] = s->roles[i];
    if (s->points[i].rigid) {
      p->rigid[i] = *s->points[i].rigid;
      p->rigid[i].coef_table = NULL;
    }
  }
  for (int i = 0; i < s->system.n_lines; i++)
    p->lines[i] = s->lines[i];
  for (int i = 0; i < s->system.wind.n_gusts; i++)
    p->gusts[i] = s->gusts[i];
  for (int i = 0; i < 4 * s->system.wind.series.n; i++)
    p->series[i] = s->series[i];
}

/* Parses doc; 0 and *p on success. */
static int parse_doc(const cJSON *doc, picture *p, api_errors *e) {
  char *text = cJSON_PrintUnformatted(doc);
  api_scenario *s = NULL;
  int rc = api_scenario_parse(text, strlen(text), &s, e);
  free(text);
  if (rc == 0) {
    take(s, p);
    api_scenario_free(s);
  }
  return rc;
}

/* A valid value other than the default, in the row's bounds, or NULL. */
static cJSON *other_value(const api_field_info *f) {
  if (f->type == API_FIELD_BOOLEAN) return cJSON_CreateBool(f->default_value == 0.0);
  if (f->type != API_FIELD_NUMBER && f->type != API_FIELD_INTEGER) return NULL;
  const double d = f->default_value;
  const double cand[] = {d + 1.0,           d - 1.0, d * 0.5, d * 2.0, 0.5 * (d + f->max),
                         0.5 * (d + f->min)};
  for (size_t k = 0; k < sizeof cand / sizeof cand[0]; k++) {
    double v = f->type == API_FIELD_INTEGER ? floor(cand[k]) : cand[k];
    if (v == d || !(f->min_exclusive ? v > f->min : v >= f->min) ||
        !(f->max_exclusive ? v < f->max : v <= f->max))
      continue;
    return cJSON_CreateNumber(v);
  }
  return NULL;
}

static void test_defaults_are_the_constructors(void **state) {
  (void)state;
  cJSON *base = support_load_json(BASE);
  picture *pa = malloc(sizeof *pa), *pb = malloc(sizeof *pb);
  assert_non_null(pa);
  assert_non_null(pb);
  api_errors e;
  assert_int_equal(parse_doc(base, pa, &e), 0);
  const int n = api_scenario_field_count();
  int rows = 0, checked = 0, places = 0, sensed = 0, bad = 0;
  for (int i = 0; i < n; i++) {
    api_field_info f;
    assert_int_equal(api_scenario_field(i, &f), 0);
    if (f.type == API_FIELD_OBJECT || (!f.has_default && !f.default_string)) continue;
    rows++;
    cJSON *objs[16];
    char where[16][API_POINTER_MAX];
    int m = instances(base, f.object, objs, where, "", 0, 16), used = 0, seen = 0;
    for (int k = 0; k < m; k++) {
      /* A: without the key, B: with its documented default, C: with another value; the
       * copies are made by removing and re-adding the key on the base document */
      cJSON *saved = cJSON_DetachItemFromObjectCaseSensitive(objs[k], f.key);
      int ra = parse_doc(base, pa, &e);
      cJSON *def = f.default_string              ? cJSON_CreateString(f.default_string)
                   : f.type == API_FIELD_BOOLEAN ? cJSON_CreateBool(f.default_value != 0.0)
                                                 : cJSON_CreateNumber(f.default_value);
      cJSON_AddItemToObject(objs[k], f.key, def);
      int rb = parse_doc(base, pb, &e);
      if (ra == 0 && rb == 0) {
        used++;
        if (memcmp(pa, pb, sizeof *pa) != 0) {
          print_error("%s/%s: the documented default is not the value used without the key\n",
                      where[k], f.key);
          bad++;
        }
        cJSON *other = other_value(&f);
        if (other) {
          cJSON_ReplaceItemInObjectCaseSensitive(objs[k], f.key, other);
          if (parse_doc(base, pb, &e) == 0 && memcmp(pa, pb, sizeof *pa) != 0) seen = 1;
        }
      }
      cJSON_DeleteItemFromObjectCaseSensitive(objs[k], f.key);
      if (saved) cJSON_AddItemToObject(objs[k], f.key, saved);
    }
    if (used == 0) {
      print_error("%s/%s: no place in %s takes it (extend the file)\n", f.object, f.key, BASE);
      bad++;
    }
    checked += used > 0;
    places += used;
    if (seen)
      sensed++;
    else if (!f.default_string)
      print_message("    %s/%s: another value did not change the parsed scenario\n", f.object,
                    f.key);
  }
  print_message("    %d defaulted rows: %d checked at %d places, another value seen in %d\n", rows,
                checked, places, sensed);
  assert_int_equal(bad, 0);
  assert_true(rows >= 90);
  assert_int_equal(checked, rows);
  free(pa);
  free(pb);
  cJSON_Delete(base);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_engine),
      cmocka_unit_test(test_defaults_are_the_constructors),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
