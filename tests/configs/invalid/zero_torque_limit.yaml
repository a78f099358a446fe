# A torque limit of zero.
# nodes: controller
# expect: 'torque_limit.max[0]' | 0.0 | must be finite and > 0
/**/fjr_controller_node:
  ros__parameters:
    torque_limit:
      max: [0.0, 30.0]
