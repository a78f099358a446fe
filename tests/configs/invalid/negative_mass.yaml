# A negative link mass.
# nodes: plant
# expect: 'model.link_mass[0]' | -2.0 | must be finite and > 0
/**/fjr_plant_node:
  ros__parameters:
    model:
      link_mass: [-2.0, 2.0]
