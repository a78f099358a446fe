# A tab in the indentation (YAML forbids it).
# nodes: plant controller
# expect: malformed_tab.yaml: not valid YAML
# runtime: n/a
/**:
  ros__parameters:
	control_rate: 1000.0
