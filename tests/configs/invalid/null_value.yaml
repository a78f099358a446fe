# A name without a value.
# nodes: plant controller
# expect: 'diagnostics_period' | empty value (null)
# runtime: n/a
/**:
  ros__parameters:
    diagnostics_period:
