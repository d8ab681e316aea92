# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: trot-long
  description: 'trot-long: trot reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.5
    LH: 0.5
    RH: 0.0
  frequency_scale: 0.9717216291551415
  hip_amplitude: 1.1584551894001736
  knee_amplitude: 0.7766705313414418
  hip_bias_rad: 0.13225912062296982
  knee_bias_rad: -0.017292820677622573
evaluation:
  score: 0.7486164953402952
  seconds: 10.0
  distance_m: 8.8234
  speed_mps: 0.8823
  yaw_drift_deg: -1.6658
  fell: false
  fell_at_s: null
  duty_factor: 0.3013
  foot_slip_mps: 0.3408
  max_tracking_error_deg: 15.5572
  rms_tracking_error_deg: 3.0093
  min_height_m: 0.1942
  energy_j: 189.3633
  payload_speed_mps: 0.8785
  payload_fell: false
  frequency_hz: 2.3798
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/stoch.yaml --gait trot --name trot-long --bound hip_amplitude=1.15:1.6 --seed 0 --out gaits/sources/trot-long.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T07:27:19+00:00'
  library: gaits/stoch.yaml
  search_wall_s: 324.5
  method: cross-entropy, 10 iterations x 24, 6 elites
