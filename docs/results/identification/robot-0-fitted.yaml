# stoch-pi robot profile (stoch-robot/1)
format: stoch-robot/1
joints:
  LF_hip:
    kp: 29.897404063303878
    kd: 0.11838455019875263
    no_load_speed_deg_s: 461.9274901101786
    latency_ms: 0.07131257811737764
    offset_deg: -0.05302775587691059
  LF_knee:
    kp: 38.58711098315224
    kd: 0.12490660731693236
    no_load_speed_deg_s: 538.5188923304833
    latency_ms: 2.3415860967840127
    offset_deg: -0.009806607900947019
  RF_hip:
    kp: 30.223327310343272
    kd: 0.11963449382211862
    no_load_speed_deg_s: 462.1493978705204
    latency_ms: 0.09457769063295496
    offset_deg: -0.000808999518051995
  RF_knee:
    kp: 29.474513625523347
    kd: 0.12207864078899637
    no_load_speed_deg_s: 760.604751738923
    latency_ms: 0.0003093648594736351
    offset_deg: 0.0007462884207409411
  LH_hip:
    kp: 29.967170781779984
    kd: 0.1198795648230645
    no_load_speed_deg_s: 462.1124424869623
    latency_ms: 2.470253824324614e-07
    offset_deg: 0.002134998547599539
  LH_knee:
    kp: 32.40824170924532
    kd: 0.11201157774071302
    no_load_speed_deg_s: 1459.3193155527001
    latency_ms: 2.150450212710915
    offset_deg: -0.0034597043377934357
  RH_hip:
    kp: 29.698720395033035
    kd: 0.11948924541507007
    no_load_speed_deg_s: 464.28238382356693
    latency_ms: 1.6154970026270765e-09
    offset_deg: -0.03602597099932345
  RH_knee:
    kp: 30.963639295404793
    kd: 0.12127337782356826
    no_load_speed_deg_s: 360.78183656351104
    latency_ms: 1.089487905210065e-06
    offset_deg: 0.004741337362452666
payload_kg: 0.086
foot_friction: 0.8
uncertainty:
  kp: 15.427156
  kd: 0.023503
  no_load_speed_deg_s: 654.750521
  latency_ms: 2.453339
  offset_deg: 0.085523
  payload_kg: 0.1418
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
  robot: model
