# Words in a list of doubles.
# nodes: controller
# expect: 'gains.k_d' | ["a", "b"] | expected double array of length 2, got string array
/**/fjr_controller_node:
  ros__parameters:
    gains:
      k_d: [a, b]
