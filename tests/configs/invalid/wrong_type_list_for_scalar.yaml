# A list for a double.
# nodes: plant controller
# expect: 'diagnostics_period' | [1.0, 2.0] | expected double, got double array
/**:
  ros__parameters:
    diagnostics_period: [1.0, 2.0]
