# A list of a number and a word.
# nodes: plant controller
# expect: 'model.stiffness' | a list must hold values of one type
# runtime: n/a
/**:
  ros__parameters:
    model:
      stiffness: [100.0, a]
