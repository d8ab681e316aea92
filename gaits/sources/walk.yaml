# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: walk
  description: 'walk derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.5314578620702419
    LH: 0.7152081057882697
    RH: 0.20102835870456728
  frequency_scale: 1.0845169531369647
  hip_amplitude: 0.7961237914900434
  knee_amplitude: 0.5943424092132272
  hip_bias_rad: -0.01896216474313852
  knee_bias_rad: -0.23703841778653456
evaluation:
  score: 0.48800217635570964
  seconds: 10.0
  distance_m: 4.8602
  speed_mps: 0.486
  yaw_drift_deg: 2.6276
  fell: false
  fell_at_s: null
  duty_factor: 0.3357
  foot_slip_mps: 0.0749
  max_tracking_error_deg: 5.7114
  rms_tracking_error_deg: 1.1819
  min_height_m: 0.2074
  energy_j: 118.1638
  payload_speed_mps: 0.49
  payload_fell: false
  frequency_hz: 3.2596
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait walk --seed 0 --out gaits/sources/walk.yaml
  seed: 0
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:08:26+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 184.6
  method: cross-entropy, 10 iterations x 24, 6 elites
