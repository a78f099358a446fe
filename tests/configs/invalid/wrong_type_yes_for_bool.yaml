# YAML 1.2 reads `yes` as a string, not a bool.
# nodes: plant
# expect: 'joint_limits.enabled' | "yes" | expected bool, got string
/**/fjr_plant_node:
  ros__parameters:
    joint_limits:
      enabled: yes
