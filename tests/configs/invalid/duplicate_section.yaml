# The same section twice.
# nodes: plant controller
# expect: duplicate_section.yaml: not valid YAML | "/**" | duplicated key
# runtime: n/a
/**:
  ros__parameters:
    control_rate: 1000.0
/**:
  ros__parameters:
    clock_mode: realtime
