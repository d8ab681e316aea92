# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 24.178
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: -3.512
  LF_knee:
    kp: 27.396
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: 4.726
  RF_hip:
    kp: 28.435
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: 3.899
  RF_knee:
    kp: 28.647
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: 3.224
  LH_hip:
    kp: 23.653
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: -0.2
  LH_knee:
    kp: 28.101
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: -2.676
  RH_hip:
    kp: 28.717
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: 3.019
  RH_knee:
    kp: 28.591
    kd: 0.1425
    no_load_speed_deg_s: 421.1
    latency_ms: 18.6
    offset_deg: 4.235
payload_kg: 0.16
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
  robot: drawn 10
