# A quoted list.
# nodes: controller
# expect: 'gains.k_p' | "10, 10" | expected double array of length 2, got string
/**/fjr_controller_node:
  ros__parameters:
    gains:
      k_p: "10, 10"
