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
  frequency_scale: 1.1665834178057957
  hip_amplitude: 0.9061173524596504
  knee_amplitude: 1.0764383512509927
  hip_bias_rad: 0.20524279676023938
  knee_bias_rad: 0.2044600806353315
  synergy_step:
    S:
    - [0.00195364784, -0.0135572564, -0.00204148148, -0.00683290195, 0.00195364784, -0.0135572564, -0.0134984508, 0.00346075382]
    - [-0.00343554597, 0.0302818042, -0.00397505065, 0.00674630129, -0.00343554597, 0.0302818042, 0.00154384251, -0.0136162045]
    - [0.00133507873, 0.0172278796, -0.000201326655, 0.00962042054, 0.00133507873, 0.0172278796, 0.032495279, -0.00924874619]
    - [0.00365326316, 0.00461683355, 0.00173151181, 0.0159115185, 0.00365326316, 0.00461683355, 0.000201532011, 0.03142608]
    Z: [-0.00359407956, 0.00193081319, -0.00309438318, -0.017748165, -0.00359407956, 0.00193081319, 0.0154921091, 0.0206229847]
evaluation:
  score: 0.5033941618577582
  seconds: 10.0
  distance_m: 6.2514
  speed_mps: 0.6251
  yaw_drift_deg: -0.7894
  fell: false
  fell_at_s: null
  duty_factor: 0.3932
  foot_slip_mps: 0.3325
  max_tracking_error_deg: 16.0988
  rms_tracking_error_deg: 2.855
  min_height_m: 0.1785
  energy_j: 175.055
  heading_wander_deg: 10.0061
  payload_speed_mps: 0.6246
  payload_fell: false
  frequency_hz: 2.5207
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.reshape gaits/sources/phase_shifted.yaml --gait pace --from-spec gaits/sources/pace-shape.yaml --synergy-iterations 16 --synergy-span 0.04 --seed 0 --out gaits/sources/pace.yaml
  seed: 0
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-22T11:51:45+00:00'
  library: gaits/sources/phase_shifted.yaml
  search_wall_s: 442.3
  method: the shape of gaits/sources/pace-shape.yaml; then the synergy, 16 iterations within +-0.04 rad
