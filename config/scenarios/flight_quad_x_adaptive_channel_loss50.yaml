# The adaptive law of Ch. 5 tuned for flight at 1 kHz with rotor limits: gains for this vehicle and
# rate (not the thesis constants, which diverge at 1 kHz), alpha_hat projected onto [0.5, 5] and held
# while a rotor is at a limit, estimates starting at 1. Hand-written (not from the thesis).
name: flight_quad_x_adaptive_channel_loss50
description: Flight, quad_x, adaptive flight tuning (projection, frozen while saturated), hover 2 m, 50% loss of every channel at 5 s
duration: 30.0
control_rate: 1000.0
physics_substeps: 2
model: rigid_body
measurement: odometry
vehicle: {geometry: quad_x, arm_length: 0.305, torque_ratio: 0.02}
actuators: {thrust_min: 0.0, thrust_max: 3.75, time_constant: 0.03}
initial: {attitude_deg: [0.0, 0.0, 0.0]}
reference:
  mode: position
  waypoints: [{time: 0.0, position: [0.0, 0.0, 2.0]}]
controller:
  type: adaptive
  c1: [2.0, 15.0, 15.0, 15.0]
  c2: [4.0, 15.0, 15.0, 15.0]
  gamma: [0.5, 0.0005, 0.0005, 0.0005]
  alpha_initial: [1.0, 1.0, 1.0, 1.0]
  alpha_min: 0.5
  alpha_max: 5.0
  freeze_on_saturation: true
  position: {kp: 6.0, kd: 4.5, ki: 2.0}
events:
- {time: 5.0, type: channel_loss, channels: [1, 2, 3, 4], effectiveness: 0.5}
