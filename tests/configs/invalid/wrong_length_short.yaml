# One link length for two links.
# nodes: plant
# expect: 'model.link_length' | [0.5] | expected 2 values, got 1
/**/fjr_plant_node:
  ros__parameters:
    model:
      link_length: [0.5]
