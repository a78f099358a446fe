# A negative watchdog timeout.
# nodes: plant
# expect: 'watchdog.timeout' | -0.1 | must be finite and > 0
/**/fjr_plant_node:
  ros__parameters:
    watchdog:
      timeout: -0.1
