# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 33.0406696829139
    kd: 0.10575055583668809
    no_load_speed_deg_s: 413.2249183822202
    latency_ms: 3.889979762359245
    offset_deg: -0.7991667791229732
  LF_knee:
    kp: 33.44355737933313
    kd: 0.11080495903011144
    no_load_speed_deg_s: 412.0827475511575
    latency_ms: 4.182873685601058
    offset_deg: 1.208053185078926
  RF_hip:
    kp: 28.43312614826774
    kd: 0.10046485736337854
    no_load_speed_deg_s: 415.2506882894657
    latency_ms: 4.07942951548659
    offset_deg: 4.955933979754404
  RF_knee:
    kp: 31.4328850994186
    kd: 0.10315531976907433
    no_load_speed_deg_s: 473.2928724495899
    latency_ms: 4.021098316800948
    offset_deg: 4.508673775935856
  LH_hip:
    kp: 32.36980790569128
    kd: 0.09874368954012001
    no_load_speed_deg_s: 416.03969529191255
    latency_ms: 4.008576648712126
    offset_deg: -0.4098432912628188
  LH_knee:
    kp: 35.130370653017934
    kd: 0.10765023873036451
    no_load_speed_deg_s: 532.3889433000363
    latency_ms: 4.28549363101431
    offset_deg: 2.573988998551412
  RH_hip:
    kp: 33.20759365573387
    kd: 0.09849176994119782
    no_load_speed_deg_s: 415.64069600704175
    latency_ms: 4.091716853742921
    offset_deg: -0.05441672100057206
  RH_knee:
    kp: 33.98468800879258
    kd: 0.10376596366428542
    no_load_speed_deg_s: 410.52889634168895
    latency_ms: 4.211615196738455
    offset_deg: 0.30953137367092004
payload_kg: 0.691
foot_friction: 0.8
uncertainty:
  kp: 8.102042
  kd: 0.014537
  no_load_speed_deg_s: 461.69517
  latency_ms: 0.694812
  offset_deg: 0.074405
  payload_kg: 0.221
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
