# Two YAML documents: the second would be ignored.
# nodes: plant controller
# expect: two_documents.yaml: the file holds 2 YAML documents
# runtime: n/a
/**:
  ros__parameters:
    control_rate: 1000.0
---
/**:
  ros__parameters:
    control_rate: 500.0
