# A section named by a list.
# nodes: plant controller
# expect: section key Array | is not a node name
# runtime: n/a
? [a, b]
: ros__parameters:
    control_rate: 1000.0
