/* api/safety.h - the safety limits of a run (issue 20): the result's "safety" block.
 *
 * DESIGN
 * A tracker fed every sampled row of a run (like api/extremes.h, from t = 0: the whole run,
 * ramp-in included), then summarised into result.safety:
 *   lines.<line>: largest axial force over the line's elements and end tensions at the samples
 *     and when; with a breaking load (sim/break.h) the minimum factor of safety
 *     FoS = breaking load / that tension and when (null without a load); whether it broke;
 *   clearance: the lowest height above the ground (z = 0) of the tether nodes (every free
 *     interior node; a fixed anchor is on the ground by design) and of each body (a sphere's
 *     bottom, z - d/2; a streamlined hull's lowest point, z_B - (L/2 |sin theta| + R cos theta)
 *     with B from the attitude channels: the hull's bounding ellipse in its vertical plane,
 *     roll ignored), and when and where;
 *   winches.<line> (with a controller): the fraction of control updates at which the winch
 *     was limited by its speed or power (sim_control_metrics.saturated_updates / updates);
 *   pressure_height (a body with a ballonet or a gas section, api_safety_set_pressure_height):
 *     the pressure height, the body's highest altitude above sea level, the margin.
 * Each limit is a structured warning when crossed (thresholds in the scenario's "safety"
 * section, api_safety_limits): fos-low (FoS below fos_warn, default 2), ground-clearance
 * (below clearance_m, default 0 m), winch-saturation (fraction above saturation_fraction,
 * default 0.05), pressure-height (margin below pressure_height_margin_m, default 0 m). With
 * fos_fail > 0 a sample whose FoS falls below it stops the run (api_safety_add returns 1 and
 * api_safety_failure describes it). No I/O; allocation only in api_safety_new.
 */
#ifndef API_SAFETY_H
#define API_SAFETY_H

#include <cjson/cJSON.h>

#include "sim/control.h"
#include "sim/run.h"
#include "sim/system.h"

/* The thresholds (scenario "safety"; api/scenario.c parses them). */
typedef struct api_safety_limits {
  double fos_warn;                 /* warn below this factor of safety (-), default 2 */
  double fos_fail;                 /* fail the run below it (-); 0 (default) = never */
  double clearance_m;              /* warn when a node or body gets lower than this (m), 0 */
  double saturation_fraction;      /* warn above this winch saturation fraction (-), 0.05 */
  double pressure_height_margin_m; /* warn below this pressure height margin (m), 0 */
} api_safety_limits;

api_safety_limits api_safety_default_limits(void);

typedef struct api_safety api_safety;

/* A tracker for the rows of channels ch of model m (the row is ch->n wide, without time).
 * NULL when out of memory. */
api_safety *api_safety_new(const sim_model *m, const sim_channels *ch,
                           const api_safety_limits *lim);
void api_safety_free(api_safety *s);

/* The pressure height of the aerostat point (m above sea level) (a ballonet or gas section);
 * without it the block has no pressure_height. */
void api_safety_set_pressure_height(api_safety *s, int point, double pressure_height_m);

/* One sampled row at t_s. Returns 1 when the factor of safety fell below fos_fail (the run
 * should stop), else 0. */
int api_safety_add(api_safety *s, double t_s, const double *row);

/* The failure's text (after api_safety_add returned 1): where (the line) and the message. */
void api_safety_failure(const api_safety *s, double *t_s, char *where, size_t wlen, char *msg,
                        size_t mlen);

/* The block into out["safety"] and its warnings into warnings (an array); ctl (NULL: none)
 * gives the winch saturation; d the broken lines. */
void api_safety_json(const api_safety *s, const sim_data *d, const sim_control *ctl,
                     const sim_control_def *cd, cJSON *out, cJSON *warnings);

#endif
