# An infinite control rate.
# nodes: plant controller
# expect: 'control_rate' | inf | must be within [1, 100000]
/**:
  ros__parameters:
    control_rate: .inf
