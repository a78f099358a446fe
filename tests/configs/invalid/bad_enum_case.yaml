# Enum spellings are case-sensitive.
# nodes: plant
# expect: 'watchdog.action' | "Brake" | must be one of brake, damping, zero_torque
/**/fjr_plant_node:
  ros__parameters:
    watchdog:
      action: Brake
