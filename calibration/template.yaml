# stoch-pi calibration (stoch-calibration/1) -- a commented TEMPLATE for a real robot.
#
# Do not walk on these numbers: they are typical values for 180-degree digital servos, not your robot's.
# `stoch-pi calibrate --out calibration/robot.yaml` measures them; `stoch-pi calibrate --check FILE` checks a file.
#
# Angles follow stoch_pi/robot.py: zero = the zero pose (foot straight below the hip, 19.5 cm away),
# + hip swings the foot forward, + knee bends the leg. Pulses are microseconds.
format: stoch-calibration/1
pwm:
  frequency_hz: 100              # Kondo KRS servos accept a period of 8-20 ms; analog servos want 50
  reference_clock_hz: 25000000   # the PCA9685 oscillator is off by a few %: measure the output and correct this
joints:
  LF_hip:
    channel: 0                   # PCA9685 output 0..15, each used once
    zero_us: 1500                # pulse at the zero pose
    us_per_rad: 636.6            # signed: 2000 us per 180 deg servo travel is 636.6 us/rad; negative = mirrored servo
    min_us: 700                  # safe pulse range, never below 500 us (50-200 us pulses are Kondo commands)
    max_us: 2300
    encoder_zero_count: 512      # EMS22A reading at the zero pose (0..1023)
    encoder_direction: 1         # +1 if counts grow with the joint angle, -1 otherwise
  LF_knee: {channel: 1, zero_us: 1500, us_per_rad: 636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: 1}
  RF_hip: {channel: 2, zero_us: 1500, us_per_rad: -636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: -1}
  RF_knee: {channel: 3, zero_us: 1500, us_per_rad: -636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: -1}
  LH_hip: {channel: 4, zero_us: 1500, us_per_rad: 636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: 1}
  LH_knee: {channel: 5, zero_us: 1500, us_per_rad: 636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: 1}
  RH_hip: {channel: 6, zero_us: 1500, us_per_rad: -636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: -1}
  RH_knee: {channel: 7, zero_us: 1500, us_per_rad: -636.6, min_us: 700, max_us: 2300, encoder_zero_count: 512, encoder_direction: -1}
