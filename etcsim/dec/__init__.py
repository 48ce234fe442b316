"""Distributed estimation and control of range-based target pursuit (thesis Ch. 6, spec 06).

Pure numerics so far: `st_curves` (the spatial-temporal curves (6.14)-(6.17)) and `control`
(the input matrix Delta (6.20)-(6.21), the tracking errors and the kinematic law (6.25)). The
model ``dec`` builds on them.
"""
