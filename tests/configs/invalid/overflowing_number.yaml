# A literal beyond the largest double reads as infinity.
# nodes: plant
# expect: 'model.gravity' | inf | must be finite and >= 0
/**/fjr_plant_node:
  ros__parameters:
    model:
      gravity: 1e999
