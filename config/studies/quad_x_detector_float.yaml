# The fault detector against a floating rotor on the noisy quad_x flight vehicle hovering: 200
# flights, one rotor (at random) floating (a new thrust drawn in [0.5, 2.5) N each control step, its
# hover share 1.5 N) from a random time between 3 and 5 s, silent, each flight with its own sensor
# noise and draws, 3 s after it. Columns first_detection_* and last_detection_*: the fast test's
# verdict and the one standing at the end (the slower test may move it and tell the kind apart).
# Table: quadftc detect --isolation FOLDER
# Run: quadftc study config/studies/quad_x_detector_float.yaml
name: quad_x_detector_float
base: flight_quad_x_noisy_rotor1_loss50
set:
  duration: 8.0
  detector: {}
  events:
    - {time: 4.0, type: rotor_float, rotors: [1], low: 0.5, high: 2.5, seed: 1}
members: 200
seed: 5
vary:
  sensor.seed: {grid: {from: 1, to: 200, count: 200}}
  events[0].rotors: {choice: [[1], [2], [3], [4]]}
  events[0].time: {uniform: [3.0, 5.0]}
  events[0].seed: {grid: {from: 1, to: 200, count: 200}}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - events[0].time
    - events[0].rotors
  bins: 8
chunk_size: 100
