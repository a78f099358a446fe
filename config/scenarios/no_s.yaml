# Fig.3 comparison: the same controller without the vibration suppression term s, no external force.
/**/fjr_plant_node:
  ros__parameters:
    force_events: {start: [], end: [], ramp: [], fx: [], fy: []}
/**/fjr_controller_node:
  ros__parameters:
    law: unified_no_s
