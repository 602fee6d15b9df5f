# Position hold at 2 m on an x quadrotor with real limits, a silent 50% loss of rotor 1 at 5 s.
# Hand-written (not from the thesis). Vehicle: Table 3-1 mass and inertia on PX4's quad x frame
# (arm 0.305 m, k_m/k_f 0.02 m), rotor thrust 0 .. 2.5 x hover (3.75 N), 30 ms motor lag.
name: flight_quad_x_rotor1_loss50
description: Flight, quad_x, hover 2 m above the start, rotor 1 at 50% from 5 s (silent), limits and lag on
duration: 30.0
control_rate: 1000.0
physics_substeps: 2
model: rigid_body
measurement: odometry
vehicle:
  geometry: quad_x
  arm_length: 0.305
  torque_ratio: 0.02
actuators:
  thrust_min: 0.0
  thrust_max: 3.75
  time_constant: 0.03
initial:
  attitude_deg: [0.0, 0.0, 0.0]
reference:
  mode: position
  waypoints:
  - {time: 0.0, position: [0.0, 0.0, 2.0], yaw_deg: 0.0}
controller:
  type: lyapunov
  ka: [5.0, 15.0, 15.0, 15.0]
  kb: [30.0, 15.0, 15.0, 15.0]
  position: {kp: 6.0, kd: 4.5, ki: 2.0, i_max: 2.0, tilt_max_deg: 30.0}
events:
- {time: 5.0, type: rotor_loss, rotors: [1], effectiveness: 0.5}
criterion: {altitude: 2.0, angle_deg: 10.0}
