# A lower joint limit above the upper one.
# nodes: plant
# expect: 'joint_limits.lower[0]' | 1.0 | must be < joint_limits.upper[0] = 0.5
# runtime: 'joint_limits.lower' is read-only
/**/fjr_plant_node:
  ros__parameters:
    joint_limits:
      lower: [1.0, -1.0]
      upper: [0.5, 1.0]
