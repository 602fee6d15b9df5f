# False alarms of the fault detector (its residual test, detector.test: glr) over 10 flight-hours
# of healthy waypoint flight on the noisy quad_x flight vehicle: 1,800 flights of 20 s, each with
# its own sensor noise, flying three 3-4 m moves and back, a payload change of up to +-30% of the
# mass and of each inertia at a random time (mid-move or hovering), and the true mass up to 10%
# off from the start. No rotor fault: every detection is a false alarm (column detections).
# Run: quadftc study config/studies/quad_x_detector_false_alarms.yaml
name: quad_x_detector_false_alarms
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
    - {time: 0.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
    - {time: 6.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
members: 1800
seed: 1
vary:
  sensor.seed: {grid: {from: 1, to: 1800, count: 1800}}
  events[0].mass_scale: {uniform: [0.9, 1.1]}
  events[1].time: {uniform: [2.0, 18.0]}
  events[1].mass_scale: {uniform: [0.7, 1.3]}
  events[1].inertia_scale: {uniform: [0.7, 1.3]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - events[1].mass_scale
    - events[1].inertia_scale
  bins: 12
chunk_size: 200
