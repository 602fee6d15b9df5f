# Upset recovery after a complete rotor loss on the quad_x flight vehicle with drag (the spin
# recovery, controller.recovery): the vehicle starts 10 m up, tilted up to 45 deg about each axis
# and turning at up to 5 rad/s, and a random rotor fails (annunciated) within its first second.
# Survived: back within 0.5 m of the setpoint at 15 s, and never 12 m from it (the setpoint is 12 m
# above the floor: it never fell that far). Run: quadftc study config/studies/quad_x_upset_recovery.yaml
# (about 19 CPU-s for the 1,000 members in the batch engine's one-by-one loop, compiled; about 7
# CPU-s in its SIMD lanes once they are compiled: chunks of 500 fill four blocks of lanes, two per core)
name: quad_x_upset_recovery
base: flight_quad_x_rotor1_failure
set:
  duration: 15.0
  initial: {position: [0.0, 0.0, 10.0], attitude_deg: [0.0, 0.0, 0.0], rates_deg: [0.0, 0.0, 0.0]}
members: 1000
seed: 1
vary:
  events[0].rotors: {choice: [[1], [2], [3], [4]]}
  events[0].time: {uniform: [0.0, 1.0]}
  initial.attitude_deg[0]: {uniform: [-45.0, 45.0]}
  initial.attitude_deg[1]: {uniform: [-45.0, 45.0]}
  initial.rates_deg[0]: {uniform: [-286.0, 286.0]}
  initial.rates_deg[1]: {uniform: [-286.0, 286.0]}
survival: {max_final_position_error_m: 0.5, max_peak_position_error_m: 12.0}
figures:
  survival_over:
    - initial.attitude_deg[0]
    - events[0].rotors
  heatmap:
    - initial.attitude_deg[0]
    - initial.attitude_deg[1]
  bins: 10
chunk_size: 500
