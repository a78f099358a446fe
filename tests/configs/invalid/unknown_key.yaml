# A misspelt shared parameter.
# nodes: plant controller
# expect: unknown parameter 'control_rat' | did you mean control_rate
# runtime: unknown parameter 'control_rat'
/**:
  ros__parameters:
    control_rat: 1000.0
