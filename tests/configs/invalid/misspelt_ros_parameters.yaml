# `ros_parameters` with one underscore.
# nodes: plant controller
# expect: unexpected key String("ros_parameters") | only `ros__parameters` is allowed
# runtime: n/a
/**:
  ros_parameters:
    control_rate: 1000.0
