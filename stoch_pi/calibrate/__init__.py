"""Calibration: the maths (fit.py), the interactive session (session.py), the terminal around it (tool.py)."""
