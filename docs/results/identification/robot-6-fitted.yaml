# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 33.5390166469631
    kd: 0.10236659217329158
    no_load_speed_deg_s: 326.45127281040214
    latency_ms: 1.9999999999999577e-10
    offset_deg: 3.5255784677497335
  LF_knee:
    kp: 32.370313291511025
    kd: 0.09635066972889528
    no_load_speed_deg_s: 263.53257416369706
    latency_ms: 1.9999999999999577e-10
    offset_deg: -4.619182985284202
  RF_hip:
    kp: 32.62699485709829
    kd: 0.10246251898543778
    no_load_speed_deg_s: 327.91592093093124
    latency_ms: 1.9999999999999577e-10
    offset_deg: 2.3005760960053743
  RF_knee:
    kp: 31.477966117788032
    kd: 0.09963714794217114
    no_load_speed_deg_s: 336.0319699204832
    latency_ms: 2.0000000000003129e-10
    offset_deg: -3.2209476204393814
  LH_hip:
    kp: 32.124400001327196
    kd: 0.10127204553919317
    no_load_speed_deg_s: 326.32497837149305
    latency_ms: 1.999999999999602e-10
    offset_deg: 3.6478756306539055
  LH_knee:
    kp: 33.18723343126399
    kd: 0.10067684043740334
    no_load_speed_deg_s: 825.929827291375
    latency_ms: 1.999999999999602e-10
    offset_deg: 0.4342470591429074
  RH_hip:
    kp: 34.559529517474196
    kd: 0.10280528314167944
    no_load_speed_deg_s: 326.14071769865785
    latency_ms: 1.999999999999602e-10
    offset_deg: -2.0073218522329404
  RH_knee:
    kp: 23.85182310155034
    kd: 0.08664156276972718
    no_load_speed_deg_s: 352.30016414507315
    latency_ms: 1.9999999999997798e-10
    offset_deg: -0.7209985494820564
payload_kg: 0.0
foot_friction: 0.8
uncertainty:
  kp: 6.387518
  kd: 0.005951
  no_load_speed_deg_s: 418.422035
  latency_ms: 1.270869
  offset_deg: 0.09891
  payload_kg: 1.5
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
