# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: pace
  description: 'pace derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.4897490192426029
    LH: 0.04515257726539937
    RH: 0.5644540570158829
  frequency_scale: 0.926421621654855
  hip_amplitude: 0.9061173524596504
  knee_amplitude: 1.0764383512509927
  hip_bias_rad: 0.20524279676023938
  knee_bias_rad: 0.2044600806353315
evaluation:
  score: 0.3945430372986698
  seconds: 10.0
  distance_m: 5.3688
  speed_mps: 0.5369
  yaw_drift_deg: -3.1858
  fell: false
  fell_at_s: null
  duty_factor: 0.3959
  foot_slip_mps: 0.3112
  max_tracking_error_deg: 15.1711
  rms_tracking_error_deg: 2.7338
  min_height_m: 0.1804
  energy_j: 160.1065
  payload_speed_mps: 0.4623
  payload_fell: false
  frequency_hz: 2.3458
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait pace --seed 0 --out gaits/sources/pace.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T01:50:27+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 219.9
  method: cross-entropy, 10 iterations x 24, 6 elites
