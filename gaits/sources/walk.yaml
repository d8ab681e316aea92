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
  frequency_scale: 1.1491460855892104
  hip_amplitude: 1.0564526821826508
  knee_amplitude: 1.2170918472047056
  hip_bias_rad: 0.1077308757499206
  knee_bias_rad: -0.08804573830092277
  synergy_step:
    S:
    - [-0.00357901069, 0.0182368376, -0.0170966863, 0.0121796641, 0.0376492368, -0.00539749163, 0.0145406607, 0.0149958411]
    - [-0.0079409422, -0.0299129899, 0.00300692141, -0.0347385633, -0.00836713605, 0.00433949595, -0.00729340331, 0.00298180244]
    - [0.0154926794, 0.00984175245, -0.00890433685, 0.00629662549, -0.0185489273, 0.0102902524, 0.00846237428, 0.0140323843]
    - [-0.00805115561, -0.0118529076, -0.0137582759, -0.00904255417, -0.0100454155, 0.00344039818, -0.00375103917, -0.0246197655]
    Z: [-0.02269981, 0.0251647493, 0.0130448174, -0.00651535087, 0.0101109427, 0.0049594471, 0.00591073852, -0.00786442665]
evaluation:
  score: 0.4784042257390332
  seconds: 10.0
  distance_m: 5.8483
  speed_mps: 0.5848
  yaw_drift_deg: -0.857
  fell: false
  fell_at_s: null
  duty_factor: 0.3577
  foot_slip_mps: 0.3216
  max_tracking_error_deg: 20.9315
  rms_tracking_error_deg: 2.848
  min_height_m: 0.2014
  energy_j: 178.1848
  heading_wander_deg: 9.2324
  payload_speed_mps: 0.6068
  payload_fell: false
  frequency_hz: 2.1424
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait walk --from-spec gaits/sources/walk-shape.yaml --synergy-iterations 16 --synergy-span 0.04 --seed 0 --out gaits/sources/walk.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-22T08:22:08+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 231.6
  method: the shape of gaits/sources/walk-shape.yaml; then the synergy, 16 iterations within +-0.04 rad
