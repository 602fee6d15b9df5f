# The thesis' Ch. 4 reference (z_r = 1 + 0.1 t, angles 30 -> 10 deg) flown fault free on the quad_x preset
# (README 'Bring your own vehicle'): Table 3-1 mass and inertia, arm 0.305 m, k_m/k_f 0.02 m, no limits.
name: frame_quad_x_fault_free
description: Thesis reference, fault free, quad_x frame (arm 0.305 m, k_m/k_f 0.02 m), ka=5, kb=30
vehicle:
  geometry: quad_x
  arm_length: 0.305
  torque_ratio: 0.02
controller: {type: lyapunov, ka: 5.0, kb: 30.0}
