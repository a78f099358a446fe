# A control law that does not exist.
# nodes: controller
# expect: 'law' | "pid" | must be one of unified, unified_no_s, motor_pd, rrc
/**/fjr_controller_node:
  ros__parameters:
    law: pid
