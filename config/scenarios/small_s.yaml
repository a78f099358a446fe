# Fig.4 setting (1): small vibration suppression parameters, no external force.
/**/fjr_plant_node:
  ros__parameters:
    force_events: {start: [], end: [], ramp: [], fx: [], fy: []}
/**/fjr_controller_node:
  ros__parameters:
    gains:
      alpha1: [1.0, 0.8]
      alpha2: [0.2, 0.1]
      alpha3: [0.9, 1.0]
      rho: [0.3, 0.3]
