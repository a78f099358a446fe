# A joint without a spring (both nodes declare model.stiffness).
# nodes: plant controller
# expect: 'model.stiffness[1]' | 0.0 | must be finite and > 0
/**:
  ros__parameters:
    model:
      stiffness: [100.0, 0.0]
