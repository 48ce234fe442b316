"""Shared estimation numerics for thesis Chapters 4-6: numpy only, no simpy, no engine.

`gaussian` holds `Estimate`, the information form and the KL divergence; `kalman` the filter base
with its model hooks; `motion` the kinematic transitions and the three process-noise conventions;
`ranges` the range, its Jacobians and the squared-range signals; `trajectories` the exogenous
paths; `fim` the Bayesian FIM of ranges, its bounds and ideal geometries (spec 05 §3-§4);
`range_array` the EKF of one target ranged by several trackers (spec 05 §5.2); `gaussian_sum`
a Gaussian sum of such EKFs for a multimodal start; `covariances` the covariances of scenario
files.
"""

from etcsim.estimation.fim import (
    GeometryResidual,
    InformationBound,
    attains_bound_a,
    attains_bound_b,
    bound_a,
    bound_b,
    depth_ratio,
    direction_cosines,
    fim_a,
    fim_b,
    fim_closed_a,
    fim_closed_b,
    fim_step_linear,
    geometry_residual_a,
    geometry_residual_b,
    horizontal_radius,
    joint_log_det,
    measurement_lags,
    omega,
)
from etcsim.estimation.gaussian import (
    Estimate,
    Information,
    from_information,
    kl_divergence,
    symmetrise,
    to_information,
)
from etcsim.estimation.gaussian_sum import (
    GaussianSumFilter,
    Mixture,
    hermite_split,
    log_likelihood,
    split_gaussian,
)
from etcsim.estimation.kalman import ExtendedKalmanFilter, KalmanFilter, Measurement, Update
from etcsim.estimation.motion import (
    scaled_sample_noise,
    state_dim,
    substep_noise,
    transition,
    white_noise_acceleration,
)
from etcsim.estimation.range_array import RangeArrayEKF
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
    "GaussianSumFilter",
    "GeometryResidual",
    "InformationBound",
    "Mixture",
    "attains_bound_a",
    "attains_bound_b",
    "bound_a",
    "bound_b",
    "depth_ratio",
    "direction_cosines",
    "fim_a",
    "fim_b",
    "fim_closed_a",
    "fim_closed_b",
    "fim_step_linear",
    "geometry_residual_a",
    "geometry_residual_b",
    "horizontal_radius",
    "joint_log_det",
    "measurement_lags",
    "omega",
    "RangeArrayEKF",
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
    "hermite_split",
    "log_likelihood",
    "split_gaussian",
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
