# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 30.922
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: -4.339
  LF_knee:
    kp: 30.227
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: 3.413
  RF_hip:
    kp: 26.764
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: -4.333
  RF_knee:
    kp: 30.847
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: -1.557
  LH_hip:
    kp: 26.691
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: -0.697
  LH_knee:
    kp: 31.076
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: 4.661
  RH_hip:
    kp: 29.627
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: 0.6220000000000001
  RH_knee:
    kp: 32.087
    kd: 0.1145
    no_load_speed_deg_s: 451.5
    latency_ms: 0.8
    offset_deg: -2.411
payload_kg: 0.145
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
  robot: drawn 11
