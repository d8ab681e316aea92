# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: bound
  description: 'bound derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.013290841725657466
    LH: 0.5192674331924736
    RH: 0.5093011150256784
  frequency_scale: 0.8869273912974912
  hip_amplitude: 0.6880233815391392
  knee_amplitude: 0.5893348097021862
  hip_bias_rad: 0.15801841342750622
  knee_bias_rad: -0.35113558072279055
evaluation:
  score: 0.2321477887814598
  seconds: 10.0
  distance_m: 2.4267
  speed_mps: 0.2427
  yaw_drift_deg: 3.2794
  fell: false
  fell_at_s: null
  duty_factor: 0.5166
  foot_slip_mps: 0.0887
  max_tracking_error_deg: 15.138
  rms_tracking_error_deg: 3.1882
  min_height_m: 0.2054
  energy_j: 116.4327
  payload_speed_mps: 0.2216
  payload_fell: false
  frequency_hz: 2.6658
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait bound --seed 0 --out gaits/sources/bound.yaml
  seed: 0
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:18:50+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 361.8
  method: cross-entropy, 10 iterations x 24, 6 elites
