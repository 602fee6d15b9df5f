# Single-rotor loss on the two flight hexarotors (hexa_x and the alternating hexa_ppnnpn; limits
# 0 .. 2.5 x hover share, 30 ms motor lag, position hold 2 m above the start), annunciated to the
# allocator: which rotor, how much effectiveness is left (near 0: a failure), when it happens, and the
# true mass 20% either side of what the controller assumes. After a failure the allocator gives
# up the zero yaw moment before thrust, roll and pitch (docs/flight.md).
# Run: quadftc study config/studies/hexa_single_rotor_loss.yaml
name: hexa_single_rotor_loss
base: flight_hexa_x_rotor1_failure
set:
  duration: 8.0
  events:
    - {time: 0.0, type: uncertainty, mass_scale: 1.0}
    - {time: 2.0, type: rotor_loss, rotors: [1], effectiveness: 0.5, annunciated: true}
members: 10000
seed: 1
vary:
  vehicle.geometry: {choice: [hexa_x, hexa_ppnnpn]}
  events[1].rotors: {choice: [[1], [2], [3], [4], [5], [6]]}
  events[1].effectiveness: {uniform: [0.0, 1.0]}
  events[1].time: {uniform: [1.0, 4.0]}
  events[0].mass_scale: {uniform: [0.8, 1.2]}
  events[1].annunciated: {choice: [true, false]}
survival: {max_final_position_error_m: 0.5, max_peak_tilt_deg: 60.0}
figures:
  survival_over:
    - events[1].effectiveness
    - events[1].annunciated
  heatmap:
    - events[1].effectiveness
    - events[0].mass_scale
  bins: 20
chunk_size: 2000
