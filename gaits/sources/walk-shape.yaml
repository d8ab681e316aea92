# a reshaped derived gait found by sim_backend.reshape
format: stoch-derive/1
derive:
- name: walk
  description: 'walk derived from trot: phase shifts, reshaped by sim_backend.reshape'
  phase_offsets:
    LF: 0.0
    RF: 0.4632219449403512
    LH: 0.720309542362949
    RH: 0.2472541470597931
  frequency_scale: 1.0105390593597237
  hip_amplitude: 1.0564526821826508
  knee_amplitude: 1.2170918472047056
  hip_bias_rad: 0.1077308757499206
  knee_bias_rad: -0.08804573830092277
evaluation:
  score: 0.4120658705568536
  seconds: 10.0
  distance_m: 5.2563
  speed_mps: 0.5256
  yaw_drift_deg: -0.4901
  fell: false
  fell_at_s: null
  duty_factor: 0.3532
  foot_slip_mps: 0.2896
  max_tracking_error_deg: 24.2142
  rms_tracking_error_deg: 3.331
  min_height_m: 0.2016
  energy_j: 180.57
  payload_speed_mps: 0.5453
  payload_fell: false
  frequency_hz: 2.1333
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait walk --seed 0 --out gaits/sources/walk.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-15T01:46:47+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 262.3
  method: cross-entropy, 10 iterations x 24, 6 elites
