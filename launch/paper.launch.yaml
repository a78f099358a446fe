# The paper's scenario as two ROS 2 processes; the same as paper.launch.py (see there):
#   ros2 launch fjr paper.launch.yaml [namespace:=/robot1] [params_file:=FILE] [overlay:=FILE]
#       [clock_mode:=realtime|lockstep] [use_sim_time:=false] [log_level:=info]
launch:
  - arg: {name: namespace, default: "", description: namespace of both nodes}
  - arg: {name: params_file, default: "$(find-pkg-share fjr)/config/paper.yaml",
          description: ROS 2 params file for both nodes}
  - arg: {name: overlay, default: "", description: "optional second params file, applied after params_file"}
  - arg: {name: clock_mode, default: realtime, description: "realtime | lockstep (the plant publishes /clock)",
          choice: [{value: realtime}, {value: lockstep}]}
  - arg: {name: use_sim_time, default: "false", description: realtime plant follows an external /clock,
          choice: [{value: "true"}, {value: "false"}]}
  - arg: {name: log_level, default: info, description: "log level of both nodes (--ros-args --log-level)"}
  # params_file, then overlay (if given), then each node's own overrides. (Not `$(not-equals
  # '$(var overlay)' '')`: launch 3.4.3 parses an empty quoted argument '' as the text "[]".)
  - group:
      - set_parameters_from_file: {filename: "$(var params_file)"}
      - set_parameters_from_file: {filename: "$(var overlay)", if: "$(not-equals '_$(var overlay)' '_')"}
      - node:
          pkg: fjr
          exec: fjr_plant_node
          name: fjr_plant_node
          namespace: "$(var namespace)"
          ros_args: "--log-level $(var log_level) --enclave /fjr/fjr_plant_node"
          output: screen
          on_exit: shutdown
          param:
            - {name: clock_mode, value: "$(var clock_mode)"}
            - {name: use_sim_time, value: "$(var use_sim_time)"}
      - node:
          pkg: fjr
          exec: fjr_controller_node
          name: fjr_controller_node
          namespace: "$(var namespace)"
          ros_args: "--log-level $(var log_level) --enclave /fjr/fjr_controller_node"
          output: screen
          on_exit: shutdown
          param:
            - {name: clock_mode, value: "$(var clock_mode)"}
            - {name: use_sim_time, value: "$(var use_sim_time)"}
