# The fault detector (its residual test) against small losses in waypoint flight on the noisy
# quad_x flight vehicle: 1,000 flights of 20 s flying three 3-4 m moves and back, one rotor losing
# 5-30% of its effectiveness at a random time (mid-move or hovering), silent, each flight with its
# own sensor noise and the true mass up to 10% off. Columns first_detection_time, _rotor: the
# detection delay and whether the right rotor is named, against the loss and the time.
# Run: quadftc study config/studies/quad_x_detector_losses.yaml
name: quad_x_detector_losses
base: flight_quad_x_noisy_rotor1_loss50_active
set:
  duration: 20.0
  controller: {type: lyapunov, ka: [5.0, 15.0, 15.0, 15.0], kb: [30.0, 15.0, 15.0, 15.0],
               position: {kp: 6.0, kd: 4.5, ki: 2.0}, fault_source: none}
  reference:
    mode: position
    waypoints:
      - {time: 0.0, position: [0.0, 0.0, 2.0]}
      - {time: 4.0, position: [3.0, 0.0, 2.0]}
      - {time: 8.0, position: [3.0, 3.0, 3.0]}
      - {time: 12.0, position: [0.0, 3.0, 2.0]}
      - {time: 16.0, position: [0.0, 0.0, 2.0]}
  detector: {}
  events:
    - {time: 0.0, type: uncertainty, mass_scale: 1.0}
    - {time: 6.0, type: rotor_loss, rotors: [1], effectiveness: 0.9}
members: 1000
seed: 2
vary:
  sensor.seed: {grid: {from: 1, to: 1000, count: 1000}}
  events[0].mass_scale: {uniform: [0.9, 1.1]}
  events[1].rotors: {choice: [[1], [2], [3], [4]]}
  events[1].time: {uniform: [2.0, 18.0]}
  events[1].effectiveness: {uniform: [0.7, 0.95]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - events[1].effectiveness
    - events[1].rotors
  bins: 10
chunk_size: 200
