# `ros__parameters` holding a value.
# nodes: plant controller
# expect: section '/**': `ros__parameters` must be a mapping
# runtime: n/a
/**:
  ros__parameters: 1000.0
