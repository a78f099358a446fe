# Baseline: resonance ratio control (the paper's ref. [16]) on the compliance scenario. The paper gives
# no RRC gains; ours impose the resonance ratio √5 and a critically damped pole pair at each joint's
# antiresonance (see fjr_core::controller::RrcGains). Overlay on config/paper.yaml (add
# scenarios/regulation.yaml for Fig.3's regulation run).
/**/fjr_controller_node:
  ros__parameters:
    law: rrc
