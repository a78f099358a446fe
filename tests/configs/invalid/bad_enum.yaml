# A clock mode that does not exist.
# nodes: plant controller
# expect: 'clock_mode' | "real_time" | must be one of realtime, lockstep
/**:
  ros__parameters:
    clock_mode: real_time
