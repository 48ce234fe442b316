"""Observability of range-based localization and single-beacon navigation (spec 04, thesis Ch. 4).

Pure numerics (numpy and scipy; no simpy, no engine). `regressors` builds the regressors F(t),
the lifts w = f(x0) and the LTV models of Methods 1 and 2 (§4-§6); `gramian` the raw Gramian
and the normalised rank test (§8.2); `mirror` the moving-mirror test with explicit twins (§8.3);
`twins` the multi-start twin search (§8.4); `report` the verdict of `observability_report`
(§8.5-§8.6) and the batch least-squares localizer (§7.4).

Models: ``fixed`` (A), ``known_velocity`` (K), ``const_velocity`` (B), ``const_accel`` (C),
``nav_current`` (NAV) and ``nav_known_current``.
"""

from etcsim.observability.gramian import (
    GramianSVD,
    column_normalize,
    gramian,
    normalized_gramian_svd,
    quadrature_weights,
)
from etcsim.observability.mirror import MirrorResult, mirror_test
from etcsim.observability.regressors import (
    MODEL_DEGREE,
    Model,
    NavModel,
    TargetModel,
    equivalent_target,
    integrate_velocity,
    lift,
    ltv_model,
    model_degree,
    regressor,
    regressor_difference,
    regressor_nav,
)
from etcsim.observability.report import ObservabilityReport, batch_localize, observability_report
from etcsim.observability.twins import find_twins, model_ranges

__all__ = [
    "MODEL_DEGREE",
    "GramianSVD",
    "MirrorResult",
    "Model",
    "NavModel",
    "ObservabilityReport",
    "TargetModel",
    "batch_localize",
    "column_normalize",
    "equivalent_target",
    "find_twins",
    "gramian",
    "integrate_velocity",
    "lift",
    "ltv_model",
    "model_degree",
    "mirror_test",
    "model_ranges",
    "normalized_gramian_svd",
    "observability_report",
    "quadrature_weights",
    "regressor",
    "regressor_difference",
    "regressor_nav",
]
