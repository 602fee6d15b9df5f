# Ch. 6 Qball-X4: PWM plant with the 'stable' battery, qball_mapper with voltage compensation.
# Generated: quadftc params ch6_battery_stable_compensated. Use with --ros-args --params-file.
/plant:
  ros__parameters:
    control_rate: 1000.0
    physics_substeps: 1
    model: simplified
    uncertainty_reading: physical
    ground: true
    mode: lockstep
    duration: 30.0
    vehicle:
      mass: 1.4
      inertia:
      - 0.03
      - 0.03
      - 0.04
      gravity: 9.81
      drag:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      - 0.0
      geometry: thesis_plus
      arm_length: 0.2
      torque_ratio: 0.2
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
      - 0.0
      - 0.0
      - 0.0
      rates_deg:
      - 0.0
      - 0.0
      - 0.0
    input: pwm
    motor:
      gain: 120.0
      bandwidth: 15.0
      nominal_voltage: 11.3
      voltage_exponent: 2.0
      pwm_min: 0.0
      pwm_max: 1.0
      current_coeff: 0.6
    battery:
      cells: 3
      packs: 2
      capacity_mah: 2500.0
      resistance: 0.02
      soc: 0.5711536472228429
      noise_std: 0.01
      ripple_amplitude: 0.02
      ripple_frequency: 3.0
      seed: 1
/controller:
  ros__parameters:
    controller_type: lyapunov
    vehicle:
      mass: 1.4
      inertia:
      - 0.03
      - 0.03
      - 0.04
      gravity: 9.81
      geometry: thesis_plus
      arm_length: 0.2
      torque_ratio: 0.2
    actuators:
      thrust_limited: false
      time_constant:
      - 0.0
      - 0.0
      - 0.0
      - 0.0
    reference_mode: thesis
    reference:
      altitude_initial: 0.4
      altitude_rate: 0.0
      attitude_deg:
      - 0.0
      - 0.0
      - 0.0
    lyapunov:
      ka_z: 1.8
      ka_roll: 1.8
      ka_pitch: 1.8
      ka_yaw: 1.8
      kb_z: 0.9
      kb_roll: 0.9
      kb_pitch: 0.9
      kb_yaw: 0.9
/fault_injector:
  ros__parameters:
    scenario: ch6_battery_stable_compensated
/qball_mapper:
  ros__parameters:
    compensation: true
    motor:
      gain: 120.0
      bandwidth: 15.0
      nominal_voltage: 11.3
      voltage_exponent: 2.0
      pwm_min: 0.0
      pwm_max: 1.0
      current_coeff: 0.6
