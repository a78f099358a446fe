# Two event starts, one of everything else.
# nodes: plant
# expect: 'force_events.end' | [8.5] | must have as many entries as force_events.start (2)
# runtime: 'force_events.start' is read-only
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [7.0, 9.0]
      end: [8.5]
      ramp: [0.04]
      fx: [1.5]
      fy: [-2.0]
