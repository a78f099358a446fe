# The mode thresholds in the wrong order.
# nodes: controller
# expect: 'mode.compliance_below' | 0.9 | must be < mode.vibration_suppression_above = 0.1
# runtime: 'mode.compliance_below' | 0.9 | must be < mode.vibration_suppression_above = 0.9
/**/fjr_controller_node:
  ros__parameters:
    mode:
      compliance_below: 0.9
      vibration_suppression_above: 0.1
