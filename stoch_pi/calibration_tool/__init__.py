"""The calibration tool (``stoch-pi calibrate``): the maths (fit.py), the interactive session (session.py), the
terminal around it (tool.py). The calibration itself, its file and its mapping, is ``stoch_pi.calibration``."""
