# Ramps longer than half the event.
# nodes: plant
# expect: 'force_events.ramp[0]' | 1.0 | must be at most half the event length (0.75)
# runtime: 'force_events.start' is read-only
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [7.0]
      end: [8.5]
      ramp: [1.0]
      fx: [1.5]
      fy: [-2.0]
