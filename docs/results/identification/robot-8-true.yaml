# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.352
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -1.639
  LF_knee:
    kp: 31.811
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -3.497
  RF_hip:
    kp: 28.463
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -0.497
  RF_knee:
    kp: 33.112
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: 2.963
  LH_hip:
    kp: 32.829
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -2.694
  LH_knee:
    kp: 29.428
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -4.48
  RH_hip:
    kp: 33.384
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -0.9540000000000001
  RH_knee:
    kp: 28.305
    kd: 0.1044
    no_load_speed_deg_s: 376.9
    latency_ms: 17.8
    offset_deg: -3.015
payload_kg: 0.054
foot_friction: 0.8
uncertainty: {}
provenance:
  command: stoch-pi bench-identify --robots 12 --workers 2 --out docs/results
  seed: 0
  commit: e9446034fe8fbfdd25c5aee2cf233991dffdc36e
  versions:
    python: 3.11.7
    stoch-pi: 0.1.0
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-25T00:32:00+00:00'
  robot: drawn 8
