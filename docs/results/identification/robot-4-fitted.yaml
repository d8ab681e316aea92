# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.997836799681462
    kd: 0.11889439338491757
    no_load_speed_deg_s: 459.2233255436819
    latency_ms: 0.08474075070858239
    offset_deg: -5.052231026658781
  LF_knee:
    kp: 31.908734545173672
    kd: 0.10490984168625002
    no_load_speed_deg_s: 835.6444102371806
    latency_ms: 2.6094891524794965
    offset_deg: 4.981417679004845
  RF_hip:
    kp: 30.26980973378098
    kd: 0.11966396940881593
    no_load_speed_deg_s: 459.0527886183277
    latency_ms: 0.07538402819929385
    offset_deg: -4.99732367995217
  RF_knee:
    kp: 30.1132116293678
    kd: 0.11732347117990007
    no_load_speed_deg_s: 369.51089031536156
    latency_ms: 0.11410637666002943
    offset_deg: 4.9785488163687335
  LH_hip:
    kp: 29.989881349404715
    kd: 0.11829845403138119
    no_load_speed_deg_s: 462.8372850825635
    latency_ms: 0.08218396534060712
    offset_deg: -2.995821939236904
  LH_knee:
    kp: 37.59610190485182
    kd: 0.1271580588185508
    no_load_speed_deg_s: 273.43609116820005
    latency_ms: 0.2857420293694963
    offset_deg: 2.963081491580327
  RH_hip:
    kp: 29.85257438950708
    kd: 0.12046204280140181
    no_load_speed_deg_s: 461.6981122232749
    latency_ms: 5.955852109238082e-11
    offset_deg: -3.004298839516552
  RH_knee:
    kp: 30.80767192809569
    kd: 0.1197915560171395
    no_load_speed_deg_s: 441.5519268239565
    latency_ms: 1.999999999999602e-10
    offset_deg: 3.004803146060424
payload_kg: 0.1624
foot_friction: 0.8
uncertainty:
  kp: 12.102011
  kd: 0.018501
  no_load_speed_deg_s: 1381.352197
  latency_ms: 1.582586
  offset_deg: 0.072601
  payload_kg: 0.13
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
  robot: offsets to 5 deg
