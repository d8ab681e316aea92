# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.92427688925558
    kd: 0.11823249678021916
    no_load_speed_deg_s: 462.0287321433755
    latency_ms: 20.084893121033968
    offset_deg: -0.05312505533179382
  LF_knee:
    kp: 31.735852923542396
    kd: 0.12555520051722974
    no_load_speed_deg_s: 341.46436019572957
    latency_ms: 19.969241619489217
    offset_deg: 0.0026808525768932407
  RF_hip:
    kp: 30.205211776359775
    kd: 0.11954277538806408
    no_load_speed_deg_s: 462.25246671570545
    latency_ms: 20.094898182211274
    offset_deg: -0.000765865495400195
  RF_knee:
    kp: 30.69497589463746
    kd: 0.12367350550162348
    no_load_speed_deg_s: 331.77127647720266
    latency_ms: 19.9978396413203
    offset_deg: -0.002573394571054408
  LH_hip:
    kp: 29.735827570669755
    kd: 0.12149535008178841
    no_load_speed_deg_s: 461.04868289097965
    latency_ms: 19.882101065612424
    offset_deg: 0.002898228300696171
  LH_knee:
    kp: 30.393414332491847
    kd: 0.11997964861699235
    no_load_speed_deg_s: 360.5760979677004
    latency_ms: 19.963963528614762
    offset_deg: 0.0006019016991232087
  RH_hip:
    kp: 29.520714712881823
    kd: 0.12051423510791542
    no_load_speed_deg_s: 463.71069336355885
    latency_ms: 19.927083029988744
    offset_deg: -0.035316540117714824
  RH_knee:
    kp: 30.517821145355743
    kd: 0.12193134955359594
    no_load_speed_deg_s: 387.3429368068569
    latency_ms: 19.967855603899157
    offset_deg: 0.00583333177747599
payload_kg: 0.0405
foot_friction: 0.8
uncertainty:
  kp: 11.818812
  kd: 0.014531
  no_load_speed_deg_s: 480.248397
  latency_ms: 1.471961
  offset_deg: 0.085616
  payload_kg: 0.1023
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
