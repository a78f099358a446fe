# A parameter named by a list.
# nodes: plant controller
# expect: parameter key Array | is not a name
# runtime: n/a
/**:
  ros__parameters:
    ? [a, b]
    : 1.0
