# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 17.929
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: 2.215
  LF_knee:
    kp: 20.181
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: 0.254
  RF_hip:
    kp: 20.121
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: -1.898
  RF_knee:
    kp: 19.037
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: -0.142
  LH_hip:
    kp: 18.908
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: 3.8950000000000005
  LH_knee:
    kp: 19.047
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: 4.34
  RH_hip:
    kp: 17.948
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: -1.422
  RH_knee:
    kp: 17.016
    kd: 0.1364
    no_load_speed_deg_s: 412.2
    latency_ms: 12.3
    offset_deg: 0.715
payload_kg: 0.193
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
  robot: drawn 7
