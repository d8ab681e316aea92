# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 33.381
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: -0.748
  LF_knee:
    kp: 29.842
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: 1.202
  RF_hip:
    kp: 28.249
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: 4.951
  RF_knee:
    kp: 31.461
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: 4.489
  LH_hip:
    kp: 33.289
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: -0.4
  LH_knee:
    kp: 30.303
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: 2.577
  RH_hip:
    kp: 33.457
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: -0.026
  RH_knee:
    kp: 30.668
    kd: 0.1007
    no_load_speed_deg_s: 415.6000000000001
    latency_ms: 4.0
    offset_deg: 0.293
payload_kg: 0.471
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
  robot: drawn 9
