# A word for a double.
# nodes: plant controller
# expect: 'control_rate' | "fast" | expected double, got string
/**:
  ros__parameters:
    control_rate: fast
