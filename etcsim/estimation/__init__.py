"""Shared estimation numerics for thesis Chapters 4-6: numpy only, no simpy, no engine.

`gaussian` holds `Estimate`, the information form and the KL divergence; `kalman` the filter base
with its model hooks; `motion` the kinematic transitions and the three process-noise conventions;
`ranges` the range, its Jacobians and the squared-range signals; `trajectories` the exogenous
paths.
"""

from etcsim.estimation.gaussian import (
    Estimate,
    Information,
    from_information,
    kl_divergence,
    symmetrise,
    to_information,
)
from etcsim.estimation.kalman import ExtendedKalmanFilter, KalmanFilter, Measurement, Update
from etcsim.estimation.motion import (
    scaled_sample_noise,
    state_dim,
    substep_noise,
    transition,
    white_noise_acceleration,
)
from etcsim.estimation.ranges import (
    range_difference_signal,
    range_jacobian,
    range_state_jacobian,
    slant_range,
    squared_range_signal,
)
from etcsim.estimation.trajectories import (
    EXAMPLE1_TARGET,
    EXAMPLE1_TRACKER,
    EXAMPLE2_BEACON,
    EXAMPLE2_LAMBDA,
    EXAMPLE2_VEHICLE,
    Cycloid,
    ExpressionPath,
    Helix,
    Trajectory,
    TrajectorySpec,
    Unicycle,
)

__all__ = [
    "EXAMPLE1_TARGET",
    "EXAMPLE1_TRACKER",
    "EXAMPLE2_BEACON",
    "EXAMPLE2_LAMBDA",
    "EXAMPLE2_VEHICLE",
    "Cycloid",
    "Estimate",
    "ExpressionPath",
    "ExtendedKalmanFilter",
    "Helix",
    "Information",
    "KalmanFilter",
    "Measurement",
    "Trajectory",
    "TrajectorySpec",
    "Unicycle",
    "Update",
    "from_information",
    "kl_divergence",
    "range_difference_signal",
    "range_jacobian",
    "range_state_jacobian",
    "scaled_sample_noise",
    "slant_range",
    "squared_range_signal",
    "state_dim",
    "substep_noise",
    "symmetrise",
    "to_information",
    "transition",
    "white_noise_acceleration",
]
