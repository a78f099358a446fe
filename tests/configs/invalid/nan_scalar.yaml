# NaN gravity.
# nodes: plant
# expect: 'model.gravity' | NaN | must be finite and >= 0
/**/fjr_plant_node:
  ros__parameters:
    model:
      gravity: .nan
