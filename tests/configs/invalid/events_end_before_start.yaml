# An event that ends before it starts.
# nodes: plant
# expect: 'force_events.end[0]' | 6.0 | must be > force_events.start[0] = 7
# runtime: 'force_events.start' is read-only
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [7.0]
      end: [6.0]
      ramp: [0.04]
      fx: [1.5]
      fy: [-2.0]
