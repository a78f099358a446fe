# NaN in the desired position.
# nodes: controller
# expect: 'desired_position[1]' | NaN | must be finite
/**/fjr_controller_node:
  ros__parameters:
    desired_position: [0.7853981633974483, .nan]
