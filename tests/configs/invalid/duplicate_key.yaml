# The same parameter twice in one mapping.
# nodes: plant controller
# expect: duplicate_key.yaml: not valid YAML | "control_rate" | duplicated key
# runtime: n/a
/**:
  ros__parameters:
    control_rate: 1000.0
    control_rate: 500.0
