# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 14.925279124864913
    kd: 0.11776160584985018
    no_load_speed_deg_s: 464.3027841535786
    latency_ms: 0.15947216453138063
    offset_deg: -0.023022956247382237
  LF_knee:
    kp: 16.129263747066783
    kd: 0.1273997207392021
    no_load_speed_deg_s: 449.6740243540187
    latency_ms: 0.1346562600045543
    offset_deg: 0.033112087280350755
  RF_hip:
    kp: 15.205855119572533
    kd: 0.12047706498636575
    no_load_speed_deg_s: 462.23493850065853
    latency_ms: 0.13963627032628048
    offset_deg: -0.012601777607521356
  RF_knee:
    kp: 16.653038827864165
    kd: 0.13003079197512987
    no_load_speed_deg_s: 445.25567511732527
    latency_ms: 0.2256932424102084
    offset_deg: 0.0006179599223740163
  LH_hip:
    kp: 14.985979825841268
    kd: 0.1202593387767295
    no_load_speed_deg_s: 462.06707488359564
    latency_ms: 1.999999999999602e-10
    offset_deg: -0.007770423908256946
  LH_knee:
    kp: 15.661834024414377
    kd: 0.1236083902842224
    no_load_speed_deg_s: 448.8587625002059
    latency_ms: 0.12306647954081802
    offset_deg: 0.006647287988402156
  RH_hip:
    kp: 15.005420801872296
    kd: 0.1203561717266521
    no_load_speed_deg_s: 461.9713775151465
    latency_ms: 1.999999999999602e-10
    offset_deg: -0.018684587836358676
  RH_knee:
    kp: 15.951742187308056
    kd: 0.12447693336638432
    no_load_speed_deg_s: 449.06230548805115
    latency_ms: 0.18400187593101133
    offset_deg: 0.029898406925584077
payload_kg: 0.1515
foot_friction: 0.8
uncertainty:
  kp: 2.111694
  kd: 0.016893
  no_load_speed_deg_s: 483.016894
  latency_ms: 1.222288
  offset_deg: 0.070768
  payload_kg: 0.1436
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
  robot: stiffness x0.5
