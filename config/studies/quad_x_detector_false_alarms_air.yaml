# False alarms of the fault detector (its residual test) in wind and with the centre of mass off
# the rotors' centre: 200 healthy 20 s waypoint flights (three 3-4 m moves and back) of the noisy
# quad_x flight vehicle with its airframe drag (sensor noise from 50 seeds), a steady wind of up
# to 3.5 m/s along each horizontal axis with Dryden gusts (each flight its own) and the centre of mass up to
# 2 cm off along each body axis. No rotor fault: every detection is a false alarm. (The wind is
# not compiled: these members run on the single-trial engine, ~2 CPU-s each.)
# Run: quadftc study config/studies/quad_x_detector_false_alarms_air.yaml
name: quad_x_detector_false_alarms_air
base: flight_quad_x_wind5_gusts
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
  sensor: {seed: 1, position_noise: 0.002, velocity_noise: 0.01, attitude_noise_deg: 0.05,
           rates_noise_dps: 0.3, position_walk: 0.0005, velocity_walk: 0.001, attitude_walk_deg: 0.01,
           rates_walk_dps: 0.01}
  disturbance: {wind: [5.0, 0.0, 0.0], gust_intensity: [0.95, 0.95, 0.5], gust_length: [67.0, 67.0, 10.0],
                seed: 1, cog_offset: [0.0, 0.0, 0.0]}
members: 200
seed: 4
vary:
  disturbance.seed: {grid: {from: 1, to: 200, count: 200}}
  sensor.seed: {choice: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 36, 37, 38, 39, 40, 41, 42, 43, 44, 45, 46, 47, 48, 49, 50]}
  disturbance.wind[0]: {uniform: [-3.5, 3.5]}
  disturbance.wind[1]: {uniform: [-3.5, 3.5]}
  disturbance.cog_offset[0]: {uniform: [-0.02, 0.02]}
  disturbance.cog_offset[1]: {uniform: [-0.02, 0.02]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - disturbance.wind[0]
    - disturbance.cog_offset[0]
  bins: 8
chunk_size: 50
