# The fault detector against a stuck rotor on the hexa_ppnnpn flight vehicle hovering, with the
# noisy quad_x's sensor: 200 flights, one rotor (at random) stuck at the thrust it delivers at a
# random time between 3 and 5 s, silent, each flight with its own sensor noise, 3 s after it.
# Columns first_detection_* and last_detection_*: the fast test's verdict and the one standing at
# the end (the slower test may move it and tell the kind apart). Table: quadftc detect --isolation
# FOLDER
# Run: quadftc study config/studies/hexa_ppnnpn_detector_stuck.yaml
name: hexa_ppnnpn_detector_stuck
base: flight_hexa_ppnnpn_rotor1_failure
set:
  duration: 8.0
  detector: {}
  sensor: {seed: 1, position_noise: 0.002, velocity_noise: 0.01, attitude_noise_deg: 0.05,
           rates_noise_dps: 0.3, position_walk: 0.0005, velocity_walk: 0.001, attitude_walk_deg: 0.01,
           rates_walk_dps: 0.01}
  events:
    - {time: 4.0, type: rotor_stuck, rotors: [1]}
members: 200
seed: 5
vary:
  sensor.seed: {grid: {from: 1, to: 200, count: 200}}
  events[0].rotors: {choice: [[1], [2], [3], [4], [5], [6]]}
  events[0].time: {uniform: [3.0, 5.0]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - events[0].time
    - events[0].rotors
  bins: 8
chunk_size: 100
