"""Distributed estimation and control of range-based target pursuit (thesis Ch. 6, spec 06).

The models ``dec`` and ``dec_coordination`` (`mechanism`) run the behaviours of `agent`,
whose trackers evaluate the closed loop inlined in plain floats (`DecTracker.loop`), on
`st_curves` (the spatial-temporal curves (6.14)-(6.17)) and `dekf` (the DEKF steps of
Algorithms 6.1-6.2 in information form). `control` (the input matrix Delta (6.20)-(6.21), the
tracking errors and the kinematic law (6.25)), `kinematics` (under-actuated trackers
(6.1)-(6.4), the attitude kept a rotation) and `coordination` (the consensus law on the path
parameters (6.44), (6.70)) hold the same formulas in numpy: the mechanism builds Delta with
them, and tests/dec/test_pinned.py holds the inlined loop to them.
"""
