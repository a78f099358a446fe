# A name no fjr node declares, in the shared section.
# nodes: plant controller
# expect: unknown parameter 'gains.k_i'
/**:
  ros__parameters:
    gains:
      k_i: [1.0, 1.0]
