/* api/scenario_lines.c - "/materials" and "/lines": materials by name or inline, line ends
 * (a point, or "point.attachment" of a streamlined body's harness), lengths, elements. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "api/scenario_in.h"
#include "sim/consts.h"

/* api/fields_sim.c's material rows; the diameter is required in a scenario */
static const unsigned char material_mask[API_MAT_N] = {API_IN_REQ, API_IN, API_IN, API_IN, API_IN,
                                                       API_IN,     API_IN, API_IN, API_IN};
const api_table scn_material_table = {.base = &api_material_table, .base_mask = material_mask};

enum { L_NAME, L_FROM, L_TO, L_LEN, L_ELEM, L_MAT, L_BREAK, L_N };
#define LINE_END_MAX (2 * SIM_NAME_MAX) /* "point.attachment" with its NUL (bytes) */
static const api_row line_rows[L_N] = {
    API_NAMEF("name", sim_line_def, name, API_REQ),
    /* a point name, or "point.attachment" for a harness attachment point of a streamlined body */
    API_STRF("from", API_REQ, LINE_END_MAX),
    API_STRF("to", API_REQ, LINE_END_MAX),
    API_NUM("length_m", sim_line_def, length_m, API_REQ | API_LO_OPEN, 0, 1e5, 0, "m"),
    API_INTR("elements", API_T_INT, sim_line_def, n_elements, API_HAS_DEF, 1, 10000, 10),
    API_SUB("material", 0),
    /* absent: the material's (sim/break.h); neither: the line does not break by load */
    API_NUM("breaking_load_N", sim_line_def, breaking_load_N, API_LO_OPEN, 0, 1e9, 0, "N"),
};
const api_table scn_line_table = API_TABLE(line_rows);

/* ---- materials ---- */

void scn_material_object(scn_ctx *c, const cJSON *obj, const char *ptr, sim_material_def *out) {
  api_material_in m = {sim_default_material_def(), NAN, NAN};
  const cJSON *mf[API_MAT_N];
  if (api_fields_object(c->errs, obj, ptr, &scn_material_table, &m, mf) != 0) return;
  const double area = SIM_PI * m.m.diameter_m * m.m.diameter_m / 4.0;
  if ((mf[API_MAT_YOUNGS] != NULL) == (mf[API_MAT_AXIAL_STIFFNESS] != NULL))
    api_errors_add(c->errs, ptr,
                   "give exactly one of youngs_modulus_Pa (Pa) and axial_stiffness_N (N); %s",
                   mf[API_MAT_YOUNGS] ? "both are given" : "neither is given");
  else if (mf[API_MAT_YOUNGS] && isfinite(m.youngs_Pa))
    m.m.axial_stiffness_N = m.youngs_Pa * area;
  if ((mf[API_MAT_DENSITY] != NULL) == (mf[API_MAT_MASS_PER_LENGTH] != NULL))
    api_errors_add(c->errs, ptr,
                   "give exactly one of density_kg_m3 (kg/m^3) and mass_per_length_kg_m (kg/m); "
                   "%s",
                   mf[API_MAT_DENSITY] ? "both are given" : "neither is given");
  else if (mf[API_MAT_DENSITY] && isfinite(m.density_kg_m3))
    m.m.mass_per_length_kg_m = m.density_kg_m3 * area;
  *out = m.m;
}

scn_material *scn_materials(scn_ctx *c, const cJSON *obj, int *n) {
  *n = 0;
  if (!obj) return NULL;
  if (!cJSON_IsObject(obj)) {
    api_errors_add(c->errs, "/materials", "must be an object of named materials, not %s",
                   api_type_name(obj));
    return NULL;
  }
  int count = api_fields_count(obj, API_MAX_MATERIALS);
  if (count > API_MAX_MATERIALS) {
    api_errors_add(c->errs, "/materials", "must have at most %d materials", API_MAX_MATERIALS);
    return NULL;
  }
  if (count == 0) return NULL;
  scn_material *mats = calloc((size_t)count, sizeof *mats);
  if (!mats) {
    api_errors_add(c->errs, "/materials", "out of memory");
    return NULL;
  }
  int i = 0;
  for (const cJSON *it = obj->child; it && i < count; it = it->next, i++) {
    char p[PTR_MAX];
    const char *key = it->string ? it->string : "";
    api_pointer_key(p, "/materials", key);
    mats[i].name = key;
    mats[i].m = sim_default_material_def();
    if (!api_is_name(key, SIM_NAME_MAX - 1))
      api_errors_add(c->errs, p, "material name must be 1 to %d characters from A-Z a-z 0-9 _ -",
                     SIM_NAME_MAX - 1);
    for (int j = 0; j < i; j++)
      if (strcmp(mats[j].name, key) == 0) {
        api_errors_add(c->errs, p, "duplicate key");
        break;
      }
    scn_material_object(c, it, p, &mats[i].m);
  }
  *n = count;
  return mats;
}

/* ---- lines ---- */

int scn_find_point(const api_scenario *s, const char *name) {
  for (int i = 0; i < s->system.n_points; i++)
    if (s->points[i].name[0] && strcmp(s->points[i].name, name) == 0) return i;
  return -1;
}

void scn_list_names(char *buf, size_t len, const api_scenario *s, const scn_material *mats,
                    int n_mats) {
  buf[0] = '\0';
  int n = mats ? n_mats : s->system.n_points;
  for (int i = 0; i < n; i++) {
    const char *nm = mats ? mats[i].name : s->points[i].name;
    if (strlen(buf) + strlen(nm) + 8 >= len) {
      api_append(buf, len, ", ", "...");
      return;
    }
    api_append(buf, len, ", ", nm);
  }
  if (!buf[0]) snprintf(buf, len, "(none)");
}
/* A line end "point" or "point.attachment" (text, at ptr) into *point and attach (SIM_NAME_MAX
 * bytes, "" for the point itself); the attachment must be one of the point's streamlined body.
 * Returns 1 when the end is resolved. */
static int parse_line_end(scn_ctx *c, const char *text, const char *ptr, const api_scenario *s,
                          int points_ok, int *point, char *attach) {
  char pname[LINE_END_MAX];
  snprintf(pname, sizeof pname, "%s", text);
  char *dot = strchr(pname, '.');
  if (dot) *dot = '\0';
  const char *aname = dot ? dot + 1 : "";
  if (!api_is_name(pname, SIM_NAME_MAX - 1) || (dot && !api_is_name(aname, SIM_NAME_MAX - 1))) {
    api_errors_add(c->errs, ptr,
                   "must be a point name or \"point.attachment\" (each name 1 to %d characters "
                   "from A-Z a-z 0-9 _ -); got \"%.48s%s\"",
                   SIM_NAME_MAX - 1, text, strlen(text) > 48 ? "..." : "");
    return 0;
  }
  if (!points_ok) return 0; /* the points are already reported */
  char names[200];
  *point = scn_find_point(s, pname);
  if (*point < 0) {
    scn_list_names(names, sizeof names, s, NULL, 0);
    api_errors_add(c->errs, ptr, "unknown point \"%s\"; points are: %s", pname, names);
    return 0;
  }
  if (!dot) return 1;
  const sim_rigid_def *r = s->points[*point].rigid;
  if (!r) {
    api_errors_add(c->errs, ptr,
                   "point \"%s\" has no attachment points: only a streamlined body (a free point "
                   "with a hull) has \"attachments\"",
                   pname);
    return 0;
  }
  names[0] = '\0';
  for (int k = 0; k < r->n_attach; k++) {
    if (strcmp(r->attach[k].name, aname) == 0) {
      snprintf(attach, SIM_NAME_MAX, "%s", aname);
      return 1;
    }
    if (r->attach[k].name[0]) api_append(names, sizeof names, ", ", r->attach[k].name);
  }
  api_errors_add(c->errs, ptr, "unknown attachment \"%s\" of point \"%s\"; its attachments are: %s",
                 aname, pname, names[0] ? names : "(none)");
  return 0;
}

static void parse_line(scn_ctx *c, const cJSON *obj, const char *ptr, api_scenario *s,
                       int points_ok, const scn_material *mats, int n_mats, sim_line_def *out) {
  sim_line_def l = sim_default_line_def();
  const cJSON *lf[L_N];
  if (api_fields_object(c->errs, obj, ptr, &scn_line_table, &l, lf) != 0) {
    *out = l;
    return;
  }
  int *ends[2] = {&l.point_a, &l.point_b};
  char *attach[2] = {l.attach_a, l.attach_b};
  const int keys[2] = {L_FROM, L_TO};
  int resolved = 0;
  for (int e = 0; e < 2; e++) {
    const cJSON *it = lf[keys[e]];
    char p[PTR_MAX];
    api_pointer_key(p, ptr, line_rows[keys[e]].key);
    if (!cJSON_IsString(it) || strlen(it->valuestring) >= LINE_END_MAX)
      continue; /* absent or malformed: already reported */
    resolved += parse_line_end(c, it->valuestring, p, s, points_ok, ends[e], attach[e]);
  }
  if (resolved == 2 && l.point_a == l.point_b && strcmp(l.attach_a, l.attach_b) == 0) {
    char p[PTR_MAX];
    api_pointer_key(p, ptr, "to");
    api_errors_add(c->errs, p,
                   "must differ from \"from\": a line joins two different points or two "
                   "different attachment points of one body (both are \"%s%s%s\")",
                   s->points[l.point_a].name, l.attach_a[0] ? "." : "", l.attach_a);
  }
  const cJSON *mat = lf[L_MAT];
  if (mat) {
    char p[PTR_MAX];
    api_pointer_key(p, ptr, "material");
    if (cJSON_IsString(mat) && mat->valuestring) {
      int k = -1;
      for (int i = 0; i < n_mats; i++)
        if (strcmp(mats[i].name, mat->valuestring) == 0) k = i;
      if (k >= 0) {
        l.material = mats[k].m;
      } else {
        char names[200];
        scn_list_names(names, sizeof names, s, mats, n_mats);
        if (!n_mats) snprintf(names, sizeof names, "(none)");
        api_errors_add(c->errs, p, "unknown material \"%.48s\"; /materials has: %s",
                       mat->valuestring, names);
      }
    } else if (cJSON_IsObject(mat)) {
      scn_material_object(c, mat, p, &l.material);
    } else {
      api_errors_add(c->errs, p,
                     "must be the name of a material in /materials or a material object, "
                     "not %s",
                     api_type_name(mat));
    }
  }
  *out = l;
}

typedef struct lines_in {
  scn_ctx *c;
  api_scenario *s;
  int points_ok;
  const scn_material *mats;
  int n_mats;
} lines_in;

static void line(void *user, const cJSON *it, const char *p, int i) {
  lines_in *in = user;
  api_scenario *s = in->s;
  parse_line(in->c, it, p, s, in->points_ok, in->mats, in->n_mats, &s->lines[i]);
  for (int j = 0; j < i && s->lines[i].name[0]; j++)
    if (strcmp(s->lines[i].name, s->lines[j].name) == 0) {
      char q[PTR_MAX];
      api_pointer_key(q, p, "name");
      api_errors_add(in->c->errs, q, "duplicate line name \"%s\" (also /lines/%d/name)",
                     s->lines[i].name, j);
      break;
    }
}

void scn_lines(scn_ctx *c, const cJSON *arr, api_scenario *s, int points_ok,
               const scn_material *mats, int n_mats) {
  int n = api_fields_array(c->errs, arr, "/lines", 0, API_MAX_LINES, "line objects", NULL, NULL);
  if (n <= 0) return;
  s->lines = calloc((size_t)n, sizeof *s->lines);
  if (!s->lines) {
    api_errors_add(c->errs, "/lines", "out of memory");
    return;
  }
  lines_in in = {c, s, points_ok, mats, n_mats};
  api_fields_each(arr, "/lines", n, line, &in);
  s->system.n_lines = n;
  s->system.lines = s->lines;
}
