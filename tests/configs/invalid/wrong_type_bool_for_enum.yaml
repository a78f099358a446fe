# A bool for an enumerated string.
# nodes: plant controller
# expect: 'clock_mode' | true | expected string, got bool
/**:
  ros__parameters:
    clock_mode: true
