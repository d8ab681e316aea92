# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: gallop
  description: 'gallop derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.09534950672460413
    LH: 0.4132581943124451
    RH: 0.5902705270453307
  frequency_scale: 0.9219758936671758
  hip_amplitude: 0.7799009028518613
  knee_amplitude: 0.8216389573237122
  hip_bias_rad: 0.006905403600173922
  knee_bias_rad: 0.31840767216408367
evaluation:
  score: -0.026465844529060575
  seconds: 10.0
  distance_m: -0.0094
  speed_mps: -0.0009
  yaw_drift_deg: -6.1369
  fell: false
  fell_at_s: null
  duty_factor: 0.4453
  foot_slip_mps: 0.133
  max_tracking_error_deg: 17.0961
  rms_tracking_error_deg: 3.2475
  min_height_m: 0.1637
  energy_j: 110.2562
  payload_speed_mps: 0.0046
  payload_fell: false
  frequency_hz: 2.3346
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait gallop --seed 0 --out gaits/sources/gallop.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T01:57:28+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 205.1
  method: cross-entropy, 10 iterations x 24, 6 elites
