"""stoch-pi: the on-robot runtime for Stoch-class quadrupeds.

Gaits are replayed from kinematic motion primitives as ``Q = P·S + Z`` (Singla et al., "Realizing Learned
Quadruped Locomotion Behaviors through Kinematic Motion Primitives").
"""

__version__ = "0.1.0"
