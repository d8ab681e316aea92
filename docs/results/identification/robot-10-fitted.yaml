# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 24.200815637315987
    kd: 0.14265788716422864
    no_load_speed_deg_s: 422.8274797753792
    latency_ms: 18.69402379368901
    offset_deg: -3.5589467360923863
  LF_knee:
    kp: 35.432490959984506
    kd: 0.16417915401458558
    no_load_speed_deg_s: 419.98485307473163
    latency_ms: 18.93359484852763
    offset_deg: 4.720800505729534
  RF_hip:
    kp: 28.50326512266562
    kd: 0.1406455568420916
    no_load_speed_deg_s: 419.56427906478666
    latency_ms: 18.71071661431869
    offset_deg: 3.8948160114096217
  RF_knee:
    kp: 29.86599525931982
    kd: 0.1451318159137995
    no_load_speed_deg_s: 430.39084027047846
    latency_ms: 18.673890218295714
    offset_deg: 3.200769150978554
  LH_hip:
    kp: 23.356370671176197
    kd: 0.1431990311265975
    no_load_speed_deg_s: 423.7844219852868
    latency_ms: 18.533600578934443
    offset_deg: -0.17871819643735776
  LH_knee:
    kp: 34.229558956167416
    kd: 0.1577363700547873
    no_load_speed_deg_s: 452.9895830157555
    latency_ms: 18.870518103456295
    offset_deg: -2.701208440450226
  RH_hip:
    kp: 28.867963528117695
    kd: 0.14355339070600995
    no_load_speed_deg_s: 423.1845256777672
    latency_ms: 18.651198900043006
    offset_deg: 3.012501727126564
  RH_knee:
    kp: 29.083586523799095
    kd: 0.14596738156773495
    no_load_speed_deg_s: 421.02342838482207
    latency_ms: 18.58692802426579
    offset_deg: 4.2329246007651
payload_kg: 0.4021
foot_friction: 0.8
uncertainty:
  kp: 14.727707
  kd: 0.037057
  no_load_speed_deg_s: 380.405117
  latency_ms: 0.773366
  offset_deg: 0.070478
  payload_kg: 0.3768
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
