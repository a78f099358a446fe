# An empty list for a 2-vector.
# nodes: controller
# expect: 'desired_position' | [] | expected 2 values, got 0
/**/fjr_controller_node:
  ros__parameters:
    desired_position: []
