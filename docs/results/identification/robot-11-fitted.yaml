# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 31.69778747173814
    kd: 0.11349666577400866
    no_load_speed_deg_s: 452.12240615456324
    latency_ms: 0.988674489259989
    offset_deg: -4.373524501893043
  LF_knee:
    kp: 30.594253343455044
    kd: 0.1159082732269948
    no_load_speed_deg_s: 443.06172765559063
    latency_ms: 0.8517438832877282
    offset_deg: 3.467785998190089
  RF_hip:
    kp: 26.648971268216293
    kd: 0.1179225271058164
    no_load_speed_deg_s: 450.2386580985588
    latency_ms: 0.5995572617346974
    offset_deg: -4.344279768469521
  RF_knee:
    kp: 32.887355670490194
    kd: 0.11875578195911675
    no_load_speed_deg_s: 457.10303182323725
    latency_ms: 0.9457528347007192
    offset_deg: -1.5632079523073603
  LH_hip:
    kp: 26.013823547505524
    kd: 0.11532596966508263
    no_load_speed_deg_s: 454.10478713094875
    latency_ms: 0.5778612738919788
    offset_deg: -0.697229402078515
  LH_knee:
    kp: 34.7288581767791
    kd: 0.12091557070641053
    no_load_speed_deg_s: 459.7986535598489
    latency_ms: 1.0194093180360182
    offset_deg: 4.664855314064469
  RH_hip:
    kp: 29.957670074666378
    kd: 0.11238158138737224
    no_load_speed_deg_s: 452.31996021546394
    latency_ms: 0.915021157024501
    offset_deg: 0.5919632429630795
  RH_knee:
    kp: 31.68723526169321
    kd: 0.10976570886034162
    no_load_speed_deg_s: 464.6731390267784
    latency_ms: 0.9618456810165561
    offset_deg: -2.417086477074071
payload_kg: 0.193
foot_friction: 0.8
uncertainty:
  kp: 14.071811
  kd: 0.01802
  no_load_speed_deg_s: 512.594286
  latency_ms: 1.61182
  offset_deg: 0.071657
  payload_kg: 0.2318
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
