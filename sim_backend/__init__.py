"""The simulated Stoch (PyBullet): model, world, servo model, the ``sim`` backend, scripted source gaits.

Imports stoch_pi, never the reverse.
"""
