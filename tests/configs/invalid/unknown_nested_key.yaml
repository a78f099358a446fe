# A misspelt nested name (gains.k_pp).
# nodes: controller
# expect: unknown parameter 'gains.k_pp'
/**/fjr_controller_node:
  ros__parameters:
    gains:
      k_pp: [10.0, 10.0]
