# Baseline: Tomei's motor-side PD with gravity compensation (ref. [5]) on the compliance scenario.
/**/fjr_controller_node:
  ros__parameters:
    law: motor_pd
