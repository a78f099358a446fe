# An integer beyond int64 reads as a double.
# nodes: plant
# expect: 'integration.substeps' | expected integer, got double
/**/fjr_plant_node:
  ros__parameters:
    integration:
      substeps: 99999999999999999999
