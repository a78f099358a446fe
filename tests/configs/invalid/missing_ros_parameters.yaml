# A node section without `ros__parameters`.
# nodes: plant controller
# expect: section '/**': unexpected key String("control_rate") | only `ros__parameters` is allowed
# runtime: n/a
/**:
  control_rate: 1000.0
