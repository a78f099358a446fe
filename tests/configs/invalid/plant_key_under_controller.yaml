# A plant parameter in the controller's section.
# nodes: controller
# expect: unknown parameter 'integration.substeps'
/**/fjr_controller_node:
  ros__parameters:
    integration:
      substeps: 4
