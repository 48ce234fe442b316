"""Distributed estimation and control of range-based target pursuit (thesis Ch. 6, spec 06).

Pure numerics so far: `st_curves` (the spatial-temporal curves (6.14)-(6.17)), `control` (the
input matrix Delta (6.20)-(6.21), the tracking errors and the kinematic law (6.25)),
`kinematics` (under-actuated trackers (6.1)-(6.4), the attitude kept a rotation),
`coordination` (the consensus law on the path parameters (6.44), (6.70)) and `dekf` (the DEKF
steps of Algorithms 6.1-6.2 in information form). The model ``dec`` builds on them.
"""
