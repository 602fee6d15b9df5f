# Single-rotor loss on the quad_x flight vehicle (limits 0 .. 2.5 x hover share, 30 ms motor lag,
# position hold 2 m above the start): which rotor, how much effectiveness is left, when it
# happens, and the true mass 20% either side of what the controller assumes.
# Run: quadftc study config/studies/quad_x_single_rotor_loss.yaml
name: quad_x_single_rotor_loss
base: flight_quad_x_rotor1_loss50
set:
  duration: 8.0
  events:
    - {time: 0.0, type: uncertainty, mass_scale: 1.0}
    - {time: 2.0, type: rotor_loss, rotors: [1], effectiveness: 0.5, annunciated: true}
members: 10000
seed: 1
vary:
  events[1].rotors: {choice: [[1], [2], [3], [4]]}
  events[1].effectiveness: {uniform: [0.0, 1.0]}
  events[1].time: {uniform: [1.0, 4.0]}
  events[0].mass_scale: {uniform: [0.8, 1.2]}
survival: {max_final_position_error_m: 0.5, max_peak_tilt_deg: 60.0}
figures:
  survival_over:  # (keys with [ ] go in block lists: YAML's [a, b] would read them as lists)
    - events[1].effectiveness
    - events[1].rotors
  heatmap:
    - events[1].effectiveness
    - events[0].mass_scale
  bins: 20
chunk_size: 2000
