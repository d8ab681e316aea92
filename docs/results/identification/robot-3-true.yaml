# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  LF_knee:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  RF_hip:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  RF_knee:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  LH_hip:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  LH_knee:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  RH_hip:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
  RH_knee:
    kp: 30.0
    kd: 0.12
    no_load_speed_deg_s: 461.0
    latency_ms: 20.0
    offset_deg: 0.0
payload_kg: 0.0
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
  robot: latency 20 ms
