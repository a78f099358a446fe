# Each value finite, but the equilibrium start K⁻¹g(q(0)) overflows.
# nodes: plant
# expect: 'initial.theta_mode' | "equilibrium" | must be finite
# runtime: 'model.gravity' is read-only
/**/fjr_plant_node:
  ros__parameters:
    model:
      gravity: 1.7976931348623157e308
