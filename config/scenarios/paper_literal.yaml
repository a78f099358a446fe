# The paper's equations with every engineering addition off: raw backward difference for θ̂̈_d,
# no torque limit, no projection on the observer's inertia estimate, no filter on ω, no end stops.
# Overlay on config/paper.yaml. What this does is documented in docs/REPRODUCTION.md.
/**/fjr_plant_node:
  ros__parameters:
    joint_limits:
      enabled: false
/**/fjr_controller_node:
  ros__parameters:
    derivative_filter:
      time_constant: 0.0
    observer:
      projection: false
    torque_limit:
      enabled: false
    omega_filter:
      rise_time_constant: 0.0
      fall_time_constant: 0.0
