"""Distributed estimation and control of range-based target pursuit (thesis Ch. 6, spec 06).

The models ``dec`` and ``dec_coordination`` (`mechanism`) run the behaviours of `agent`,
whose trackers evaluate the closed loop inlined in plain floats (`DecTracker.loop`), on
`st_curves` (the spatial-temporal curves (6.14)-(6.17)) and `dekf` (the DEKF steps of
Algorithms 6.1-6.2 in information form). `control` builds the input matrix Delta (6.20)-(6.21)
and its right inverse, `kinematics` keeps the 3-D attitude a rotation. The same equations
written plainly, to which tests/dec/test_pinned.py holds the inlined loop, are in
tests/dec/reference.py.
"""
