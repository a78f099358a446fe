# Fig.3: regulation to q_d with no external force. Overlay on config/paper.yaml.
/**/fjr_plant_node:
  ros__parameters:
    force_events: {start: [], end: [], ramp: [], fx: [], fy: []}
