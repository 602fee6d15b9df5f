# Ch. 5 adaptive controller with the thesis constants (it needs the 5 kHz control step); the fault_injector applies ch5_adaptive_loss80 (80% loss of every channel at 5 s).
# Generated: quadftc params ch5_adaptive_loss80. Use with --ros-args --params-file.
/plant:
  ros__parameters:
    control_rate: 5000.0
    physics_substeps: 1
    model: simplified
    uncertainty_reading: physical
    ground: false
    mode: lockstep
    duration: 30.0
    vehicle:
      mass: 0.612
      inertia:
      - 0.0154
      - 0.0154
      - 0.0309
      gravity: 9.81
      drag:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      geometry: thesis_plus
      arm_length: 0.305
      torque_ratio: 0.305
    actuators:
      thrust_limited: false
      time_constant:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
    initial:
      position:
      - 0.0
      - 0.0
      - 0.0
      velocity:
      - 0.0
      - 0.0
      - 0.0
      attitude_deg:
      - 30.0
      - 30.0
      - 30.0
      rates_deg:
      - 0.0
      - 0.0
      - 0.0
/controller:
  ros__parameters:
    controller_type: adaptive
    vehicle:
      mass: 0.612
      inertia:
      - 0.0154
      - 0.0154
      - 0.0309
      gravity: 9.81
      geometry: thesis_plus
      arm_length: 0.305
      torque_ratio: 0.305
    actuators:
      thrust_limited: false
      time_constant:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
    reference_mode: thesis
    reference:
      altitude_initial: 1.0
      altitude_rate: 0.1
      attitude_deg:
      - 10.0
      - 10.0
      - 10.0
    adaptive:
      c1_z: 302.0
      c1_roll: 416.0
      c1_pitch: 408.0
      c1_yaw: 390.0
      c2_z: 18.0
      c2_roll: 14.0
      c2_pitch: 15.0
      c2_yaw: 12.8
      gamma_z: 0.01
      gamma_roll: 0.015
      gamma_pitch: 0.0146
      gamma_yaw: 0.013
      alpha_initial_z: 1.0
      alpha_initial_roll: 1.0
      alpha_initial_pitch: 1.0
      alpha_initial_yaw: 1.0
/fault_injector:
  ros__parameters:
    scenario: ch5_adaptive_loss80
