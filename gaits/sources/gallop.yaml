# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: gallop
  description: 'gallop derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.008864784040066229
    LH: 0.415460172690474
    RH: 0.6292759688764732
  frequency_scale: 1.0106586307440317
  hip_amplitude: 0.8940192717682768
  knee_amplitude: 0.7242901686327673
  hip_bias_rad: 0.2659304306032974
  knee_bias_rad: -0.23100583645245015
evaluation:
  score: 0.2013126490919523
  seconds: 10.0
  distance_m: 2.5047
  speed_mps: 0.2505
  yaw_drift_deg: 1.3446
  fell: false
  fell_at_s: null
  duty_factor: 0.4556
  foot_slip_mps: 0.152
  max_tracking_error_deg: 21.8438
  rms_tracking_error_deg: 4.539
  min_height_m: 0.193
  energy_j: 143.4302
  payload_speed_mps: 0.2006
  payload_fell: false
  frequency_hz: 3.0377
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait gallop --seed 0 --out gaits/sources/gallop.yaml
  seed: 0
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:23:40+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 289.0
  method: cross-entropy, 10 iterations x 24, 6 elites
