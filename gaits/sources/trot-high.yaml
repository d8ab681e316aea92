# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: trot-high
  description: 'trot-high: trot reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.5
    LH: 0.5
    RH: 0.0
  frequency_scale: 1.0572106695023673
  hip_amplitude: 1.1037021796663449
  knee_amplitude: 1.2015246515096156
  hip_bias_rad: -0.014108481500601159
  knee_bias_rad: -0.22541047615178944
evaluation:
  score: 0.7922804165018166
  seconds: 10.0
  distance_m: 9.7031
  speed_mps: 0.9703
  yaw_drift_deg: 2.479
  fell: false
  fell_at_s: null
  duty_factor: 0.3521
  foot_slip_mps: 0.4119
  max_tracking_error_deg: 14.6335
  rms_tracking_error_deg: 3.2801
  min_height_m: 0.2057
  energy_j: 212.0916
  payload_speed_mps: 0.9605
  payload_fell: false
  frequency_hz: 2.4979
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/stoch.yaml --gait trot --name trot-high --bound knee_amplitude=1.2:1.6 --seed 0 --out gaits/sources/trot-high.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T07:32:44+00:00'
  library: gaits/stoch.yaml
  search_wall_s: 323.7
  method: cross-entropy, 10 iterations x 24, 6 elites
