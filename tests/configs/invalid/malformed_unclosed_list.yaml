# A list without its closing bracket.
# nodes: plant controller
# expect: malformed_unclosed_list.yaml: not valid YAML
# runtime: n/a
/**:
  ros__parameters:
    control_rate: [1000.0
    clock_mode: realtime
