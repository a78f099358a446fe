# Fig.4 setting (3): large vibration suppression parameters, no external force.
/**/fjr_plant_node:
  ros__parameters:
    force_events: {start: [], end: [], ramp: [], fx: [], fy: []}
/**/fjr_controller_node:
  ros__parameters:
    gains:
      alpha1: [10.0, 8.0]
      alpha2: [4.0, 2.0]
      alpha3: [9.0, 9.5]
      rho: [5.0, 5.0]
