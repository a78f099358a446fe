# A realtime priority below 0.
# nodes: plant controller
# expect: 'realtime.priority' | -1 | must be within [0, 98]
/**:
  ros__parameters:
    realtime:
      priority: -1
