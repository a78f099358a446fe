# A robustness map of the paper's robot: joint stiffness K (the plant's and the controller's
# calibrated value together, ±50 %) against λ_θ, the gain that the sufficient conditions Eq.(47)
# and Eq.(57) lines 1 and 3 weigh against K, on the paper's 12 s scenario (regulation to q_d, then
# the 2.5 N push from 7 s to 8.5 s).
#   fjr sweep examples/sweeps/stiffness_lambda.yaml -o stiffness_lambda.csv
base:
  params_files: [../../config/paper.yaml]
duration: 12.0
design: grid
parameters:
  all:model.stiffness:
    scale: [0.5, 1.5]
    steps: 21
  controller:gains.lambda_theta:
    range: [0.5, 40.0]
    steps: 20
    spacing: log
