# A control rate of zero.
# nodes: plant controller
# expect: 'control_rate' | 0.0 | must be within [1, 100000]
/**:
  ros__parameters:
    control_rate: 0.0
