# A NaN event force.
# nodes: plant
# expect: 'force_events.fy[0]' | NaN | must be finite
# runtime: 'force_events.start' is read-only
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [7.0]
      end: [8.5]
      ramp: [0.04]
      fx: [1.5]
      fy: [.nan]
