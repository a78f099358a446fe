# An initial observer inertia of zero (the observer divides by it).
# nodes: controller
# expect: 'estimates.p_theta_o[0]' | 0.0 | must be > 0
# runtime: 'estimates.p_theta_o' is read-only
/**/fjr_controller_node:
  ros__parameters:
    estimates:
      p_theta_o: [0.0, 1.5, 0.2, 0.2]
