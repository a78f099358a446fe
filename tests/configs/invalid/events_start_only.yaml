# An event start without the other arrays.
# nodes: plant
# expect: 'force_events.end' | [] | must have as many entries as force_events.start (1)
# runtime: 'force_events.start' is read-only
/**/fjr_plant_node:
  ros__parameters:
    force_events:
      start: [7.0]
