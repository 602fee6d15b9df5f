# False alarms of the fault detector (its residual test) in wind, with the centre of mass off the
# rotors' centre and a payload change, over 10 flight-hours: 1,800 healthy 20 s waypoint flights
# (three 3-4 m moves and back) of the noisy quad_x flight vehicle with its airframe drag, each
# with its own sensor noise and its own Dryden gusts, a steady wind of up to 5 m/s along each
# horizontal axis (up to 7.1 m/s across), the centre of mass up to 2 cm off along each body axis,
# the true mass up to 10% off from the start and a payload change of up to +-30% of the mass and
# of each inertia at a random time. No rotor fault: every detection is a false alarm.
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
  events:
    - {time: 0.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
    - {time: 6.0, type: uncertainty, mass_scale: 1.0, inertia_scale: 1.0}
members: 1800
seed: 4
vary:
  sensor.seed: {grid: {from: 1, to: 1800, count: 1800}}
  disturbance.seed: {integers: [1, 1000000]}
  disturbance.wind[0]: {uniform: [-5.0, 5.0]}
  disturbance.wind[1]: {uniform: [-5.0, 5.0]}
  disturbance.cog_offset[0]: {uniform: [-0.02, 0.02]}
  disturbance.cog_offset[1]: {uniform: [-0.02, 0.02]}
  events[0].mass_scale: {uniform: [0.9, 1.1]}
  events[1].time: {uniform: [2.0, 18.0]}
  events[1].mass_scale: {uniform: [0.7, 1.3]}
  events[1].inertia_scale: {uniform: [0.7, 1.3]}
survival: {max_final_position_error_m: 0.5}
figures:
  survival_over:
    - disturbance.wind[0]
    - events[1].mass_scale
  bins: 8
chunk_size: 200
