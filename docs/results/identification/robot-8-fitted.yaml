# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.513647493578954
    kd: 0.10358381789949248
    no_load_speed_deg_s: 375.24380448455037
    latency_ms: 17.838833881192862
    offset_deg: -1.6619368565209003
  LF_knee:
    kp: 30.823847187281974
    kd: 0.10167904361159091
    no_load_speed_deg_s: 375.1671892565549
    latency_ms: 17.800394718076404
    offset_deg: -3.4903673896787555
  RF_hip:
    kp: 28.66081582190162
    kd: 0.1058376834584461
    no_load_speed_deg_s: 377.9936595206636
    latency_ms: 17.832568681208734
    offset_deg: -0.49772634927850334
  RF_knee:
    kp: 35.845632317256396
    kd: 0.11080155994659326
    no_load_speed_deg_s: 303.15309194774267
    latency_ms: 17.93064978456411
    offset_deg: 2.961121986527786
  LH_hip:
    kp: 32.68426936643906
    kd: 0.10394167572751971
    no_load_speed_deg_s: 377.4662846809223
    latency_ms: 17.816714615051364
    offset_deg: -2.6872979111055195
  LH_knee:
    kp: 32.45459294197533
    kd: 0.1128198905016844
    no_load_speed_deg_s: 320.0885872207338
    latency_ms: 17.92182214171591
    offset_deg: -4.47229283116753
  RH_hip:
    kp: 33.14720719449037
    kd: 0.1042756433914567
    no_load_speed_deg_s: 378.15218966075815
    latency_ms: 17.847918596386783
    offset_deg: -0.9514406633612559
  RH_knee:
    kp: 27.968777003655287
    kd: 0.10588909878933853
    no_load_speed_deg_s: 414.80349799139
    latency_ms: 17.70237345271725
    offset_deg: -2.996427751320154
payload_kg: 0.0
foot_friction: 0.8
uncertainty:
  kp: 7.985436
  kd: 0.035886
  no_load_speed_deg_s: 444.031004
  latency_ms: 0.703236
  offset_deg: 0.043252
  payload_kg: 1.5232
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
  robot: drawn 8
