# stoch-pi calibration (stoch-calibration/1); check it with: stoch-pi calibrate --check FILE
format: stoch-calibration/1
units:
  pulses: us
  angles: rad (robot.py zero pose and signs)
pwm:
  frequency_hz: 100.0
  reference_clock_hz: 25600000.0
joints:
  LF_hip:
    channel: 0
    zero_us: 1423.0
    us_per_rad: 635.82
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 94
    encoder_direction: 1
  LF_knee:
    channel: 1
    zero_us: 1413.3
    us_per_rad: 667.94
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 932
    encoder_direction: 1
  RF_hip:
    channel: 2
    zero_us: 1609.2
    us_per_rad: -616.44
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 492
    encoder_direction: -1
  RF_knee:
    channel: 3
    zero_us: 1568.9
    us_per_rad: -620.99
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 630
    encoder_direction: -1
  LH_hip:
    channel: 4
    zero_us: 1603.7
    us_per_rad: 650.28
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 854
    encoder_direction: 1
  LH_knee:
    channel: 5
    zero_us: 1407.1
    us_per_rad: 647.63
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 342
    encoder_direction: 1
  RH_hip:
    channel: 6
    zero_us: 1414.4
    us_per_rad: -605.02
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 207
    encoder_direction: -1
  RH_knee:
    channel: 7
    zero_us: 1417.2
    us_per_rad: -665.79
    min_us: 700.0
    max_us: 2300.0
    encoder_zero_count: 845
    encoder_direction: -1
provenance:
  command: python -m sim_backend.emulated --write-calibration calibration/emulated.yaml
  seed: 2018
  versions:
    python: 3.11.7
    numpy: 2.4.6
    scipy: 1.17.1
    pybullet: 3.2.7
  date: '2026-12-13T05:00:05+00:00'
  source: the emulated robot's true mounting
