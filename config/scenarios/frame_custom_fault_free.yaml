# The thesis' Ch. 4 reference flown fault free on a custom geometry: an asymmetric 'H' quadrotor
# (front rotors 0.18 m ahead, rear ones 0.25 m behind, 0.22 m to each side), the centre of gravity
# off the rotors' centre, spins given as directions with one k_m/k_f.
name: frame_custom_fault_free
description: Thesis reference, fault free, custom asymmetric H quadrotor, ka=5, kb=30
vehicle:
  geometry: custom
  torque_ratio: 0.016
  rotors:
    positions: [[0.18, -0.22, 0.0], [-0.25, 0.22, 0.0], [0.18, 0.22, 0.0], [-0.25, -0.22, 0.0]]
    directions: [ccw, ccw, cw, cw]
controller: {type: lyapunov, ka: 5.0, kb: 30.0}
