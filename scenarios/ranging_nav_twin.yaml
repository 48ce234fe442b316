# Spec 04 RT-14, the negative control: Example 2 without the 2 sin t vertical term (u_z = -0.3),
# so the vertical displacement is a constant-velocity motion and the moving-mirror test finds a
# twin (p0' = (0, 0, -100), v_c' = (0.2, 0.3, 0.7)). Noise-free ranges, exact displacement
# increments, and both filters started at the twin: the innovations stay at rounding level
# while the position error stays at the distance between twin and truth.
extends: ranging_example2.yaml
name: ranging_nav_twin
description: negative control RT-14, navigation filters started at the twin (unobservable)
ranging:
  displacement:
    kind: expression
    components: ["50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "-0.3*t"]
  increments: exact
  range_std: 0.0
  velocity_cov: null
  prior: [0.0, 0.0, -100.0, 0.2, 0.3, 0.7]
