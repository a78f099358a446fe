# A fractional substep count.
# nodes: plant
# expect: 'integration.substeps' | 4.5 | expected integer, got double
/**/fjr_plant_node:
  ros__parameters:
    integration:
      substeps: 4.5
