# A controller gain in the plant's section.
# nodes: plant
# expect: unknown parameter 'gains.k_p'
/**/fjr_plant_node:
  ros__parameters:
    gains:
      k_p: [10.0, 10.0]
