# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 34.215
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: 3.5740000000000003
  LF_knee:
    kp: 34.856
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: -4.664
  RF_hip:
    kp: 32.885
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: 2.297
  RF_knee:
    kp: 33.676
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: -3.243
  LH_hip:
    kp: 32.479
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: 3.6320000000000006
  LH_knee:
    kp: 35.0
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: 0.415
  RH_hip:
    kp: 34.232
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: -2.003
  RH_knee:
    kp: 28.996
    kd: 0.0979
    no_load_speed_deg_s: 328.4
    latency_ms: 0.3
    offset_deg: -0.773
payload_kg: 0.017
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
  robot: drawn 6
