# A realtime priority above 98.
# nodes: plant controller
# expect: 'realtime.priority' | 99 | must be within [0, 98]
/**:
  ros__parameters:
    realtime:
      priority: 99
