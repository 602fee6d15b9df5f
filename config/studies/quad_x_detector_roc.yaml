# The fault detector's operating curve: its residual test's threshold (detector.glr_threshold)
# against what it catches and what it raises for nothing, on the noisy quad_x flight vehicle in
# waypoint flight (three 3-4 m moves and back, 20 s) with a payload change of up to +-30% at a
# random time in its first half and the true mass up to 10% off. A third of the flights have no
# rotor fault (the false alarms), a third lose 5% and a third 10% on a random rotor at a random
# time in the second half.
# Run: quadftc study config/studies/quad_x_detector_roc.yaml, then quadftc detect --roc FOLDER
name: quad_x_detector_roc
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
  detector: {glr_threshold: 100.0}
  events:
    - {time: 0.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
    - {time: 6.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
    - {time: 10.0, type: rotor_loss, rotors: [1], effectiveness: 1.0}
members: 1800
seed: 3
vary:
  detector.glr_threshold: {grid: [25.0, 50.0, 100.0, 200.0, 400.0, 800.0]}
  events[2].effectiveness: {grid: [1.0, 0.95, 0.9]}
  sensor.seed: {grid: {from: 1, to: 100, count: 100}}
  events[0].mass_scale: {uniform: [0.9, 1.1]}
  events[1].time: {uniform: [2.0, 9.5]}
  events[1].mass_scale: {uniform: [0.7, 1.3]}
  events[1].inertia_scale: {uniform: [0.7, 1.3]}
  events[2].rotors: {choice: [[1], [2], [3], [4]]}
  events[2].time: {uniform: [10.0, 18.0]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - detector.glr_threshold
    - events[2].effectiveness
  bins: 6
chunk_size: 300
