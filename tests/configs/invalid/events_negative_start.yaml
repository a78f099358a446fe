# An event before t = 0.
# nodes: plant
# expect: 'force_events.start[0]' | -1.0 | must be finite and >= 0
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [-1.0]
      end: [1.0]
      ramp: [0.0]
      fx: [1.5]
      fy: [-2.0]
