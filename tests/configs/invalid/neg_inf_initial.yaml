# An initial position of minus infinity.
# nodes: plant
# expect: 'initial.q[0]' | -inf | must be finite
/**/fjr_plant_node:
  ros__parameters:
    initial:
      q: [-.inf, 0.0]
