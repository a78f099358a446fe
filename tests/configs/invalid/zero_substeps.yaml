# No integration steps.
# nodes: plant
# expect: 'integration.substeps' | = 0: | must be an integer >= 1
/**/fjr_plant_node:
  ros__parameters:
    integration:
      substeps: 0
