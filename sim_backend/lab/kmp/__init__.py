"""Offline kMP analysis (the paper's "Realizing Behaviors through kMPs"): needs the ``analysis`` extra.

log -> trim 15 % -> cycles by peak detection -> time-normalised mean cycle -> PCA -> kMPs P, synergies S, Z
-> derived gaits by phase shifts and reshaping -> comparison by cross-covariance and delay -> figures.
"""
