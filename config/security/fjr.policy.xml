<?xml version="1.0" encoding="UTF-8"?>
<!--
  SROS2 access policy of fjr (sros2's policy format, version 0.2.0): each node is granted exactly the
  topics and services it uses (README "Topics"; fjr_ros::catalogue). Make the permissions with

    ros2 security create_permission KEYSTORE /fjr/fjr_plant_node config/security/fjr.policy.xml
    ros2 security create_permission KEYSTORE /fjr/fjr_controller_node config/security/fjr.policy.xml

  Relative names follow the profile's namespace (ns="/": the launch files' default namespace);
  `~/` names are the node's private names (its parameter services). A node started in another
  namespace needs a profile with that ns. ros2-client's own endpoints are listed too: every node has
  /rosout and /parameter_events writers and a /clock reader, and the participant's
  ros_discovery_info (sros2 adds that one to every grant itself).
-->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/fjr/fjr_plant_node">
      <profiles>
        <profile ns="/" node="fjr_plant_node">
          <topics publish="ALLOW">
            <topic>dynamic_joint_states</topic>
            <topic>joint_states</topic>
            <topic>motor_states</topic>
            <topic>fjr/wrench</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>/clock</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>fjr/torque_cmd</topic>
            <topic>fjr/wrench_cmd</topic>
            <topic>/clock</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/fjr/fjr_controller_node">
      <profiles>
        <profile ns="/" node="fjr_controller_node">
          <topics publish="ALLOW">
            <topic>fjr/torque_cmd</topic>
            <topic>fjr/controller/mode</topic>
            <topic>fjr/controller/state</topic>
            <topic>/effort_controller/commands</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>dynamic_joint_states</topic>
            <topic>joint_states</topic>
            <topic>motor_states</topic>
            <topic>fjr/wrench</topic>
            <topic>/clock</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- A monitor that may read everything but command nothing (fjr launch's monitor; fjr record
         with ROS_SECURITY_ENCLAVE_OVERRIDE=/fjr/observer; the enrolled node of tests/security.rs
         that must not reach fjr/torque_cmd). -->
    <enclave path="/fjr/observer">
      <profiles>
        <profile ns="/" node="fjr_observer">
          <topics subscribe="ALLOW">
            <topic>dynamic_joint_states</topic>
            <topic>joint_states</topic>
            <topic>motor_states</topic>
            <topic>fjr/wrench</topic>
            <topic>fjr/controller/mode</topic>
            <topic>fjr/controller/state</topic>
            <topic>fjr/torque_cmd</topic>
            <topic>fjr/wrench_cmd</topic>
            <topic>/diagnostics</topic>
            <topic>/clock</topic>
          </topics>
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
