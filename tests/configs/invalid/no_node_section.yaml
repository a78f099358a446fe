# Parameters written at the top, without a node section.
# nodes: plant controller
# expect: no_node_section.yaml: section 'control_rate' must contain `ros__parameters:`
# runtime: n/a
control_rate: 1000.0
clock_mode: realtime
