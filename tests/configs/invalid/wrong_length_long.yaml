# Five initial motor estimates for four.
# nodes: controller
# expect: 'estimates.p_theta' | [1.5, 1.5, 0.2, 0.2, 0.1] | expected 4 values, got 5
/**/fjr_controller_node:
  ros__parameters:
    estimates:
      p_theta: [1.5, 1.5, 0.2, 0.2, 0.1]
