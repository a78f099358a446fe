# A scalar at the top level.
# nodes: plant controller
# expect: top_level_scalar.yaml: a params file must be a mapping
# runtime: n/a
control_rate
