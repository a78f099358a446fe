# A mapping where a double goes: nested names that do not exist.
# nodes: plant controller
# expect: unknown parameter 'control_rate.value'
/**:
  ros__parameters:
    control_rate: {value: 1000.0}
