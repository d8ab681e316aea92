# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.49814726528731
    kd: 0.11944964563641755
    no_load_speed_deg_s: 323.33257157418086
    latency_ms: 1.9999999999999577e-10
    offset_deg: -0.054176192549149106
  LF_knee:
    kp: 30.383629179409173
    kd: 0.12140778786536402
    no_load_speed_deg_s: 325.1953118340249
    latency_ms: 1.9999999999999577e-10
    offset_deg: 0.006099744553152317
  RF_hip:
    kp: 29.870299890500227
    kd: 0.12097000093523282
    no_load_speed_deg_s: 323.2578753209853
    latency_ms: 1.9999999999999577e-10
    offset_deg: 0.0010168912069870343
  RF_knee:
    kp: 30.404880035818618
    kd: 0.12293375015777008
    no_load_speed_deg_s: 335.41448081847756
    latency_ms: 2.0000000000003129e-10
    offset_deg: -0.0014222063692781162
  LH_hip:
    kp: 29.957095800454542
    kd: 0.11881258551284038
    no_load_speed_deg_s: 321.4299479115542
    latency_ms: 1.999999999999602e-10
    offset_deg: 0.0020208585198199804
  LH_knee:
    kp: 30.897985778842923
    kd: 0.11937193269504684
    no_load_speed_deg_s: 294.40705660253764
    latency_ms: 1.999999999999602e-10
    offset_deg: -0.000850347073067286
  RH_hip:
    kp: 29.79512481643328
    kd: 0.1200412723666882
    no_load_speed_deg_s: 322.84029374559617
    latency_ms: 1.999999999999602e-10
    offset_deg: -0.037391987330788495
  RH_knee:
    kp: 31.04257282294506
    kd: 0.12246426512641546
    no_load_speed_deg_s: 315.728807221983
    latency_ms: 1.999999999999602e-10
    offset_deg: 0.004584989787896491
payload_kg: 0.0
foot_friction: 0.8
uncertainty:
  kp: 8.395748
  kd: 0.011266
  no_load_speed_deg_s: 413.833101
  latency_ms: 0.153588
  offset_deg: 0.089695
  payload_kg: 0.1169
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
  robot: no-load speed x0.7
