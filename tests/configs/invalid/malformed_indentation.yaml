# A key indented less than its siblings.
# nodes: plant controller
# expect: malformed_indentation.yaml: not valid YAML | did not find expected key | line 8 column 14
# runtime: n/a
/**:
  ros__parameters:
    control_rate: 1000.0
   clock_mode: realtime
