# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: bound
  description: 'bound derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.06458019183228549
    LH: 0.45571870458707986
    RH: 0.509662786268032
  frequency_scale: 0.8397971613128322
  hip_amplitude: 0.4361747784929166
  knee_amplitude: 0.6581184539641075
  hip_bias_rad: 0.046171459429717655
  knee_bias_rad: -0.09279773128364044
evaluation:
  score: 0.03849633356941026
  seconds: 10.0
  distance_m: 0.5723
  speed_mps: 0.0572
  yaw_drift_deg: 3.2947
  fell: false
  fell_at_s: null
  duty_factor: 0.4847
  foot_slip_mps: 0.1325
  max_tracking_error_deg: 10.1038
  rms_tracking_error_deg: 1.9174
  min_height_m: 0.2078
  energy_j: 83.5621
  payload_speed_mps: 0.0501
  payload_fell: false
  frequency_hz: 2.1265
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait bound --seed 0 --out gaits/sources/bound.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T01:54:02+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 214.3
  method: cross-entropy, 10 iterations x 24, 6 elites
