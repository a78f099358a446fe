# The paper's scenario: Table 1 plant, Eq.(61) gains, q_d of Eq.(60) and the compliance force event
# of Eq.(63). ROS 2 params-file format; node sections match the node name in any namespace.
# Engineering additions the paper does not have are ON here (torque limit, projection, filtered
# derivative, ω re-engagement filter); config/scenarios/paper_literal.yaml turns them all off.
/**:
  ros__parameters:
    control_rate: 1000.0          # Hz; dt = 1 ms
    clock_mode: realtime          # or lockstep (deterministic, /clock published by the plant)

/**/fjr_plant_node:
  ros__parameters:
    model:                        # Table 1, the "true" robot
      link_length: [0.5, 0.5]
      com_distance: [0.2, 0.2]
      link_mass: [2.0, 2.0]
      link_inertia: [0.5, 0.5]
      link_damping: [0.2, 0.2]
      stiffness: [100.0, 100.0]
      motor_inertia: [1.5, 1.5]
      motor_damping: [0.2, 0.2]
      gravity: 9.81
    integration:
      substeps: 4                 # RK4 steps per control period
    initial:
      q: [0.0, 0.0]
      dq: [0.0, 0.0]
      theta_mode: equilibrium     # θ(0) = q(0) + K⁻¹ g(q(0)): at rest, springs holding gravity
    joint_limits:
      enabled: true
      lower: [-2.9670597283903604, -2.9670597283903604]
      upper: [2.9670597283903604, 2.9670597283903604]
    force_events:                 # Eq.(63): t1 = 7 s, t2 = 8.5 s, δt = 0.04 s, a = (1.5, −2) N
      start: [7.0]
      end: [8.5]
      ramp: [0.04]
      fx: [1.5]
      fy: [-2.0]

/**/fjr_controller_node:
  ros__parameters:
    law: unified
    desired_position: [0.7853981633974483, 0.5235987755982988]   # Eq.(60): (π/4, π/6)
    force_region:
      radius: 2.0                 # R, Eq.(62)
      kappa: 10.0
    gains:                        # Eq.(61)
      k_p: [10.0, 10.0]
      k_d: [2.0, 2.0]
      gamma: [1.5, 1.5]
      alpha1: [3.8, 2.8]
      alpha2: [1.0, 0.5]
      alpha3: [3.5, 3.0]
      rho: [1.5, 1.5]
      lambda_o: 100.0
      lambda_theta: 2.0
      k_o: [80.0, 80.0]           # printed K_e
      k_theta: [50.0, 50.0]
    adaptation:
      gamma_q: [0.0005, 0.0005, 0.0005]
      gamma_theta: [0.001, 0.001, 0.005, 0.005]
      gamma_theta_bo: [0.001, 0.001]
      gamma_theta_do: [0.001, 0.001]
    model:
      stiffness: [100.0, 100.0]   # K is calibrated (known), Section 1
    estimates:                    # nominal initial estimates (see docs/REPRODUCTION.md)
      p_q: [13.734, 3.924, 3.924]
      p_theta: [1.5, 1.5, 0.2, 0.2]
      p_theta_o: [1.5, 1.5, 0.2, 0.2]
    derivative_filter:
      time_constant: 0.005
    observer:
      init: desired_input
      projection: true
      inertia_floor: 0.1
    torque_limit:
      enabled: true
      max: [30.0, 30.0]
    omega_filter:
      rise_time_constant: 0.05
      fall_time_constant: 0.0
