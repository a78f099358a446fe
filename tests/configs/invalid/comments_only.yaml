# A file of comments only.
# nodes: plant controller
# expect: comments_only.yaml: the file is empty
# runtime: n/a
# control_rate: 1000.0
