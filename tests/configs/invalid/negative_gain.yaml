# A negative derivative gain.
# nodes: controller
# expect: 'gains.k_d[1]' | -2.0 | must be finite and > 0
/**/fjr_controller_node:
  ros__parameters:
    gains:
      k_d: [2.0, -2.0]
