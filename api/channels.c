/* api/channels.c - channel descriptions (see channels.h). */
#include "api/channels.h"

#include <stdio.h>
#include <string.h>

#include "api/session.h"
#include "sim/rigid.h"
#include "sim/run.h"

static void add(cJSON *a, const char *name, const char *unit, const char *kind, const char *group,
                const char *description) {
  cJSON *o = cJSON_CreateObject();
  cJSON_AddStringToObject(o, "name", name);
  cJSON_AddStringToObject(o, "unit", unit);
  cJSON_AddStringToObject(o, "kind", kind);
  cJSON_AddStringToObject(o, "group", group);
  cJSON_AddStringToObject(o, "description", description);
  cJSON_AddItemToArray(a, o);
}

/* The line whose element or interior node is k (elements: e0 = line_elem0). */
static int line_of_elem(const sim_model *m, int e) {
  int l = 0;
  while (l + 1 < m->n_lines && m->line_elem0[l + 1] <= e)
    l++;
  return l;
}

static const char *const axis_word[3] = {"x (downwind for direction 0)", "y", "z (up)"};

/* The controller's channels and the leash pulls, by their names' endings. */
static void describe_extra(const char *name, char *d, size_t len, const char **kind, char *group,
                           size_t glen) {
  const char *dot = strrchr(name, '.');
  snprintf(group, glen, "%.*s", dot ? (int)(dot - name) : 0, name);
  *kind = "control";
  static const char *const ends[][2] = {
      {".length", "paid-out unstretched length of the winch line (the controller's actuator)"},
      {".speed", "winch reel-out speed (> 0 paying out)"},
      {".power", "winch power (tension x reel-out speed; < 0 the winch does work)"},
      {".winch_error", "winch length error: commanded minus actual paid-out length"},
      {".error", "distance of the controlled point from its target"},
      {".error_in_plane", "target error in the focal plane (seed 000's in-plane component)"},
      {".error_out_of_plane", "target error along the line of sight (out of the focal plane)"},
      {".target_x", "target position x"},
      {".target_y", "target position y"},
      {".target_z", "target position z"},
      {".pull_x", "pull of the leash on its aerostat, x (the force the aerostat feels)"},
      {".pull_y", "pull of the leash on its aerostat, y"},
      {".pull_z", "pull of the leash on its aerostat, z"}};
  for (size_t i = 0; i < sizeof ends / sizeof ends[0]; i++)
    if (dot && strcmp(dot, ends[i][0]) == 0) {
      snprintf(d, len, "%s", ends[i][1]);
      if (strncmp(ends[i][0], ".pull", 5) == 0) *kind = "line";
      return;
    }
  snprintf(d, len, "controller output");
}

int api_channels_describe(const api_scenario *sc, cJSON **out, sim_error *err) {
  *out = NULL;
  api_session *s = NULL;
  int rc = api_session_open(sc, API_SESSION_NO_INITIAL, &s, err);
  if (rc) return rc;
  const sim_model *m = s->m;
  cJSON *o = cJSON_CreateObject();
  cJSON *a = cJSON_AddArrayToObject(o, "channels");
  add(a, "t_s", "s", "time", "", "simulated time of the sample");
  static const char *const rigid[6] = {
      "heading psi (yaw about z up, from +x; unwrapped, may pass +-180)",
      "pitch theta (nose up > 0)",
      "roll phi (right side down > 0)",
      "angle of attack alpha = atan2(-v_z, v_x) of the air at the centre of buoyancy (> 0: air "
      "from below the nose)",
      "sideslip beta = asin(-v_y / |v|) (> 0: air from the right)",
      "airspeed |v| at the centre of buoyancy"};
  for (int k = 0; k < s->ch->n; k++) {
    const sim_channel *c = &s->ch->ch[k];
    char d[320], group[SIM_NAME_MAX + 24];
    const char *kind = "point";
    group[0] = 0;
    switch (c->kind) {
    case SIM_CH_POINT_POS:
      snprintf(group, sizeof group, "%s", m->points[c->index].name);
      snprintf(d, sizeof d, "position %s of point '%s'", axis_word[c->comp],
               m->points[c->index].name);
      break;
    case SIM_CH_LINE_TENSION: {
      const sim_line_def *l = &m->lines[c->index];
      kind = "line";
      snprintf(group, sizeof group, "%s", l->name);
      snprintf(d, sizeof d, "tension of line '%s' at end %c (point '%s')", l->name,
               c->comp ? 'b' : 'a', m->points[c->comp ? l->point_b : l->point_a].name);
      break;
    }
    case SIM_CH_POINT_WIND:
      kind = "wind";
      snprintf(group, sizeof group, "%s", m->points[c->index].name);
      snprintf(d, sizeof d,
               "air velocity %s at point '%s' (mean wind, gusts and turbulence; not the "
               "relative wind)",
               axis_word[c->comp], m->points[c->index].name);
      break;
    case SIM_CH_NODE_POS: {
      kind = "node";
      char where[96];
      sim_node_name(m, c->index, where, sizeof where);
      const char *sp = strchr(c->name, '.');
      snprintf(group, sizeof group, "%.*s", sp ? (int)(sp - c->name) : 0, c->name);
      snprintf(d, sizeof d, "position %s of %s", axis_word[c->comp], where);
      break;
    }
    case SIM_CH_RIGID:
      kind = "attitude";
      snprintf(group, sizeof group, "%s", m->points[m->rigids[c->index].point].name);
      snprintf(d, sizeof d, "%s of the body at point '%s'", rigid[c->comp],
               m->points[m->rigids[c->index].point].name);
      break;
    case SIM_CH_ELEM_TENSION: {
      int l = line_of_elem(m, c->index);
      kind = "element";
      snprintf(group, sizeof group, "%s", m->lines[l].name);
      snprintf(d, sizeof d,
               "axial force of element %d of line '%s' (from end a; what the equations of motion "
               "used, damping and winch length included)",
               c->index - m->line_elem0[l] + 1, m->lines[l].name);
      break;
    }
    case SIM_CH_EXTRA:
      describe_extra(c->name, d, sizeof d, &kind, group, sizeof group);
      break;
    case SIM_CH_LINE_BROKEN:
      kind = "line";
      snprintf(group, sizeof group, "%s", m->lines[c->index].name);
      snprintf(d, sizeof d, "the broken element of line '%s' (1 from end a; 0 while it is whole)",
               m->lines[c->index].name);
      break;
    default:
      snprintf(d, sizeof d, "channel");
      break;
    }
    add(a, c->name, c->unit, kind, group, d);
  }
  api_session_close(s);
  *out = o;
  return 0;
}
