# Thesis defaults (Ch. 4: ka = 5, kb = 30, Table 3-1 vehicle, 1 kHz lockstep, 30 s).
# Generated: quadftc params ch4_fault_free. Use with --ros-args --params-file.
/plant:
  ros__parameters:
    control_rate: 1000.0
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
    controller_type: lyapunov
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
    lyapunov:
      ka_z: 5.0
      ka_roll: 5.0
      ka_pitch: 5.0
      ka_yaw: 5.0
      kb_z: 30.0
      kb_roll: 30.0
      kb_pitch: 30.0
      kb_yaw: 30.0
/fault_injector:
  ros__parameters:
    scenario: ch4_fault_free
