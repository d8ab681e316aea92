# a scripted source gait found by sim_backend.search
format: stoch-foot-path/1
gait: trot
phase_offsets:
  LF: 0.0
  RF: 0.5
  LH: 0.5
  RH: 0.0
foot_path:
  frequency_hz: 3.0056167901610937
  depth_m: 0.19787248386382938
  sweep_rad: 0.2196016348180305
  lift_m: 0.02557758282121999
  duty: 0.43817482581879097
  bias_rad: -0.0017942024458071741
evaluation:
  score: 0.6701991961653415
  seconds: 10.0
  distance_m: 6.7371
  speed_mps: 0.6737
  yaw_drift_deg: -1.5188
  fell: false
  fell_at_s: null
  duty_factor: 0.3904
  foot_slip_mps: 0.055
  max_tracking_error_deg: 7.6297
  rms_tracking_error_deg: 1.3059
  min_height_m: 0.2046
  energy_j: 134.7585
  payload_speed_mps: 0.6667
  payload_fell: false
  horizon_s: 10.0
provenance:
  command: python -m sim_backend.search --seed 0 --iterations 14 --population 32 --elites 8 --out gaits/sources/trot.yaml
  seed: 0
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:05:18+00:00'
  search_wall_s: 370.1
  method: cross-entropy, 14 iterations x 32, 8 elites
