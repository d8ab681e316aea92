# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: pace
  description: 'pace derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.48699032975292567
    LH: 0.9914641329868377
    RH: 0.5042546570262662
  frequency_scale: 1.0800104850314647
  hip_amplitude: 1.0830898397363986
  knee_amplitude: 0.8890242679367758
  hip_bias_rad: 0.012412142041061388
  knee_bias_rad: 0.0010507752357983083
evaluation:
  score: 0.5732390752379938
  seconds: 10.0
  distance_m: 5.7578
  speed_mps: 0.5758
  yaw_drift_deg: -6.4424
  fell: false
  fell_at_s: null
  duty_factor: 0.2875
  foot_slip_mps: 0.0808
  max_tracking_error_deg: 24.1243
  rms_tracking_error_deg: 2.1854
  min_height_m: 0.1977
  energy_j: 167.6574
  payload_speed_mps: 0.5995
  payload_fell: false
  frequency_hz: 3.2461
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait pace --seed 0 --out gaits/sources/pace.yaml
  seed: 0
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:12:48+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 261.8
  method: cross-entropy, 10 iterations x 24, 6 elites
