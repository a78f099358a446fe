# A list at the top level.
# nodes: plant controller
# expect: top_level_list.yaml: a params file must be a mapping
# runtime: n/a
- control_rate: 1000.0
- clock_mode: realtime
