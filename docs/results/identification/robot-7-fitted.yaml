# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 17.877305689576076
    kd: 0.1356735399667672
    no_load_speed_deg_s: 410.11351777462653
    latency_ms: 12.290371034270732
    offset_deg: 2.17299729770459
  LF_knee:
    kp: 20.609162283207027
    kd: 0.13882653345287868
    no_load_speed_deg_s: 415.1745462105577
    latency_ms: 12.332882903777616
    offset_deg: 0.30937537316384583
  RF_hip:
    kp: 20.419761998214767
    kd: 0.13486604578138983
    no_load_speed_deg_s: 412.03855343112934
    latency_ms: 12.5128068438993
    offset_deg: -1.8966830572875386
  RF_knee:
    kp: 12.304598217765793
    kd: 0.1154363594400559
    no_load_speed_deg_s: 516.9409141386845
    latency_ms: 9.593930887713288
    offset_deg: -0.054933784853385945
  LH_hip:
    kp: 18.965967812334796
    kd: 0.1362440800130412
    no_load_speed_deg_s: 413.8657244254645
    latency_ms: 12.371567920013536
    offset_deg: 3.871744178214988
  LH_knee:
    kp: 22.0695774222407
    kd: 0.15420036895648825
    no_load_speed_deg_s: 403.60344901603884
    latency_ms: 12.43155026147554
    offset_deg: 4.339570072442588
  RH_hip:
    kp: 17.832036061400345
    kd: 0.13569724286387133
    no_load_speed_deg_s: 414.27192241575233
    latency_ms: 12.363034961128218
    offset_deg: -1.437848888085362
  RH_knee:
    kp: 17.85149153991876
    kd: 0.13898563758069968
    no_load_speed_deg_s: 416.1154834052754
    latency_ms: 12.47039198989647
    offset_deg: 0.7334666471457971
payload_kg: 0.0
foot_friction: 0.8
uncertainty:
  kp: 4.151189
  kd: 0.022012
  no_load_speed_deg_s: 459.71906
  latency_ms: 1.056475
  offset_deg: 0.101054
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
  robot: drawn 7
