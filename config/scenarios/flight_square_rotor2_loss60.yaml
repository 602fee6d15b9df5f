# A 2 m waypoint square at 1 kHz on the x quadrotor with real limits; rotor 2 at 60% (silent)
# from the second corner. Hand-written (not from the thesis); same vehicle as
# flight_quad_x_rotor1_loss50.
name: flight_square_rotor2_loss60
description: Flight, quad_x, 2 m square (5 s per corner) at 2 m, rotor 2 at 60% from the second corner (silent)
duration: 25.0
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
  - {time: 0.0, position: [0.0, 0.0, 2.0]}
  - {time: 5.0, position: [2.0, 0.0, 2.0]}
  - {time: 10.0, position: [2.0, 2.0, 2.0]}
  - {time: 15.0, position: [0.0, 2.0, 2.0]}
  - {time: 20.0, position: [0.0, 0.0, 2.0]}
controller:
  type: lyapunov
  ka: [5.0, 15.0, 15.0, 15.0]
  kb: [30.0, 15.0, 15.0, 15.0]
  position: {kp: 6.0, kd: 4.5, ki: 2.0, i_max: 2.0, tilt_max_deg: 30.0}
events:
- {time: 10.0, type: rotor_loss, rotors: [2], effectiveness: 0.6}
criterion: {altitude: 2.0, angle_deg: 10.0}
