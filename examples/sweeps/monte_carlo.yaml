# 1000 uncertain robots around the paper's (seeded: the same robots every time): K ±50 %, link
# masses ±30 %, the push's magnitude from 0.5× to 2×.
#   fjr sweep examples/sweeps/monte_carlo.yaml -o monte_carlo.csv
base:
  params_files: [../../config/paper.yaml]
duration: 12.0
design: monte_carlo
samples: 1000
seed: 1
parameters:
  plant:model.stiffness:
    scale: [0.5, 1.5]
  plant:model.link_mass:
    scale: [0.7, 1.3]
  plant:force_events.fx[0]:
    scale: [0.5, 2.0]
  plant:force_events.fy[0]:
    scale: [0.5, 2.0]
