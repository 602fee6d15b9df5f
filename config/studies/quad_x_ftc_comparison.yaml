# Passive vs adaptive vs active fault-tolerant control on the same faults, as the FDI literature
# asks: the noisy quad_x flight vehicle holding position, rotor 1 faulting silently at 5 s, seven
# fault kinds, four schemes, 100 seeds (sensor noise) per cell: 2,800 flights of 20 s.
# Schemes (the grid's controller values, in this order):
#   passive            the Lyapunov law with the flight gains; the detector watches, nothing acts
#   adaptive, same     the adaptive law with the passive law's inner gains (c1 = ka, c2 = kb)
#   adaptive, own      the adaptive law with its own tuning (flight_quad_x_adaptive_channel_loss50)
#   active             the Lyapunov law; the detector's verdicts reach the allocator
# Run: quadftc study config/studies/quad_x_ftc_comparison.yaml, then
#      quadftc compare --study studies/quad_x_ftc_comparison (means and 95% intervals per cell).
name: quad_x_ftc_comparison
base: flight_quad_x_noisy_rotor1_loss50
set:
  duration: 20.0
  detector: {}
members: 2800
seed: 3
vary:
  controller:
    grid:
      - {type: lyapunov, ka: [5.0, 15.0, 15.0, 15.0], kb: [30.0, 15.0, 15.0, 15.0],
         position: {kp: 6.0, kd: 4.5, ki: 2.0}, fault_source: none}
      - {type: adaptive, c1: [5.0, 15.0, 15.0, 15.0], c2: [30.0, 15.0, 15.0, 15.0],
         gamma: [0.5, 0.0005, 0.0005, 0.0005], alpha_initial: [1.0, 1.0, 1.0, 1.0], alpha_min: 0.5,
         alpha_max: 5.0, freeze_on_saturation: true, position: {kp: 6.0, kd: 4.5, ki: 2.0}, fault_source: none}
      - {type: adaptive, c1: [2.0, 15.0, 15.0, 15.0], c2: [4.0, 15.0, 15.0, 15.0],
         gamma: [0.5, 0.0005, 0.0005, 0.0005], alpha_initial: [1.0, 1.0, 1.0, 1.0], alpha_min: 0.5,
         alpha_max: 5.0, freeze_on_saturation: true, position: {kp: 6.0, kd: 4.5, ki: 2.0}, fault_source: none}
      - {type: lyapunov, ka: [5.0, 15.0, 15.0, 15.0], kb: [30.0, 15.0, 15.0, 15.0],
         position: {kp: 6.0, kd: 4.5, ki: 2.0}, fault_source: detector}
  events:
    grid:
      - [{time: 5.0, type: rotor_loss, rotors: [1], effectiveness: 0.7}]
      - [{time: 5.0, type: rotor_loss, rotors: [1], effectiveness: 0.5}]
      - [{time: 5.0, type: rotor_loss, rotors: [1], effectiveness: 0.2}]
      - [{time: 5.0, type: rotor_failure, rotors: [1]}]
      - [{time: 5.0, type: rotor_stuck, rotors: [1]}]
      - [{time: 5.0, type: rotor_float, rotors: [1], low: 0.0, high: 1.0, seed: 1}]
      - [{time: 5.0, type: intermittent, fault: {type: rotor_failure, rotors: [1]}, period: 1.0, duty: 0.5,
          until: 15.0}]
  sensor.seed: {grid: {from: 1, to: 100, count: 100}}
survival: {max_final_position_error_m: 1.0}
chunk_size: 200
