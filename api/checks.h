/* api/checks.h - warnings about a valid scenario before it runs (POST /v1/validate,
 * `aerotether validate`, the dashboard before a run is started).
 *
 * A warning never refuses a scenario; it says what is likely to go wrong or cost a lot:
 *   dt-above-estimate  dt_s is above the integrator's stable step estimate (RK4's from the
 *                      stiffest element, sim/line.h), so the run may diverge; the same
 *                      hint as a run's warning and a divergence error
 *   slack-at-start     (initial "as_given" only) elements whose given positions are
 *                      shorter than their unstretched length: slack at t = 0, per line
 *   output-large       the trajectory will pass API_OUTPUT_WARN_BYTES
 * Each is {code, message, line (when one is named), count (when counted)}, the shape of a
 * run's warnings. The checks compile the model (no statics, no run): milliseconds.
 */
#ifndef API_CHECKS_H
#define API_CHECKS_H

#include <cjson/cJSON.h>

#include "api/scenario.h"

#define API_OUTPUT_WARN_BYTES (256.0 * 1048576.0)

/* Appends the warnings of sc to the array warnings. rows, values_per_row and
 * bytes_per_value describe the trajectory the run will write (the caller's estimate);
 * bytes_per_value <= 0 skips the output check. 0, or -1 when the model cannot be built. */
int api_scenario_warnings(const api_scenario *sc, double rows, double values_per_row,
                          double bytes_per_value, cJSON *warnings);

#endif
