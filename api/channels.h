/* api/channels.h - what each trajectory channel of a scenario is: name, unit, a sentence,
 * and the point or line it belongs to (GET /v1/runs/{id}/channels, the dashboard's
 * channel picker, the report).
 *
 * The list is the run's own (api/session.h: the model's channels, the controller's, the
 * leash pulls) in the trajectory's column order after "t_s", with the output units of
 * api_channel_out (angles in degrees). Building it compiles the model only: no statics.
 */
#ifndef API_CHANNELS_H
#define API_CHANNELS_H

#include <cjson/cJSON.h>

#include "api/scenario.h"
#include "sim/error.h"

/* {"channels": [{"name", "unit", "description", "group", "kind"}, ...]} with "t_s" first;
 * kind is point, line, node, element, wind, attitude, control or time. 0, or < 0 with
 * err filled. */
int api_channels_describe(const api_scenario *sc, cJSON **out, sim_error *err);

#endif
