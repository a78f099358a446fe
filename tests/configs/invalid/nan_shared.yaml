# NaN diagnostics period.
# nodes: plant controller
# expect: 'diagnostics_period' | NaN | must be within [0.01, 3600]
/**:
  ros__parameters:
    diagnostics_period: .NaN
