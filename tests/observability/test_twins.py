"""The multi-start twin search (spec 04 §8.4) on the twin-search cases of RT-5 and RT-9.

The searches run on t in [0, 20] s (RT-5) or [0, 60] s (navigation) with Ts = 0.1 s; the RT-5
searches keep the spec's 200 starts (about 0.3 s each), the navigation one uses 20.
"""

import numpy as np
import pytest

from etcsim.estimation import ExpressionPath
from etcsim.observability import find_twins, model_ranges

X0 = np.array([3.0, -4.0, 0.5, 0.2])


def scene(tf, *components):
    """Times and positions of an `ExpressionPath` on [0, tf], Ts = 0.1 s."""
    t = np.linspace(0.0, tf, round(tf / 0.1) + 1)
    return t, ExpressionPath(components=components).position(t)


def search(model, t, p, x0, **kwargs):
    """find_twins on the noise-free ranges of x0."""
    return find_twins(model, t, [p], [model_ranges(model, t, p, x0)], **kwargs)


def test_rt5_finds_exactly_the_truth_and_the_mirror_twin():
    """RT-5: for [3t+1, sin t] the search finds (3, -4, 0.5, 0.2) and (-1, -4, 5.5, 0.2), and
    nothing else."""
    t, p = scene(20.0, "3*t + 1", "sin(t)")
    found = search("const_velocity", t, p, X0)
    assert len(found) == 2
    expected = sorted([X0.tolist(), [-1.0, -4.0, 5.5, 0.2]])
    np.testing.assert_allclose(sorted(x.tolist() for x in found), expected, atol=1e-6)


def test_rt5_gap_example_finds_only_the_truth():
    """RT-5: for [t^2/10, sin t] (singular Gramian, no mirror) only the truth is found."""
    t, p = scene(20.0, "t**2/10", "sin(t)")
    found = search("const_velocity", t, p, X0)
    assert len(found) == 1
    np.testing.assert_allclose(found[0], X0, atol=1e-6)


def test_navigation_twin_is_found():
    """RT-9 (u_z = -0.3): the search over (rho0, v_c) finds the truth and the §6.3 twin."""
    t, lam = scene(60.0, "50*sin(0.2*t)", "50*(cos(0.2*t) - 1)", "-0.3*t")
    x0 = np.array([0.0, 0.0, 50.0, 0.2, 0.3, -0.1])
    found = search("nav_current", t, lam, x0, n_starts=20)
    expected = sorted([x0.tolist(), [0.0, 0.0, -50.0, 0.2, 0.3, 0.7]])
    np.testing.assert_allclose(sorted(x.tolist() for x in found), expected, atol=1e-6)


def test_the_search_is_reproducible_from_its_seed():
    """Starts come from default_rng(seed): the same seed gives the same solutions."""
    t, p = scene(20.0, "3*t + 1", "sin(t)")
    first = search("const_velocity", t, p, X0, n_starts=10, seed=7)
    second = search("const_velocity", t, p, X0, n_starts=10, seed=7)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)


def test_bad_arguments_are_named():
    """`n_starts` < 1 and a paths/ranges count mismatch are ValueErrors naming the argument."""
    t, p = scene(20.0, "3*t + 1", "sin(t)")
    r = model_ranges("const_velocity", t, p, X0)
    with pytest.raises(ValueError, match="`n_starts` must be >= 1"):
        find_twins("const_velocity", t, [p], [r], n_starts=0)
    with pytest.raises(ValueError, match="1 `paths` but 2 `ranges`"):
        find_twins("const_velocity", t, [p], [r, r])
