# The second link's mass against the observer/motor gain λ_θ, which the sufficient conditions
# Eq.(57) lines 1 and 3 depend on: where does the paper's proof cover the robot, and where does the
# loop really settle?
#   fjr sweep examples/sweeps/mass_ratio.yaml -o mass_ratio.csv
base:
  params_files: [../../config/paper.yaml]
duration: 12.0
design: grid
parameters:
  plant:model.link_mass[1]:
    scale: [0.4, 1.6]
    steps: 19
  controller:gains.lambda_theta:
    range: [0.5, 40.0]
    steps: 20
    spacing: log
