"""The closed forms of spec 07 §9.2 against its table (S_N, G_N, S_inf, S_KT)."""

import pytest

from etcsim.network import (
    aloha_pure,
    aloha_pure_finite,
    aloha_slotted,
    aloha_slotted_finite,
    csma_nonpersistent,
)

N, T = 50, 1.0

# (G_arr, G_N, S_N, S_inf) of the pure and the slotted rows.
PURE = [
    (0.25, 0.25000, 0.15306, 0.15163),
    (0.5, 0.49998, 0.18719, 0.18394),
    (1.0, 0.99980, 0.13947, 0.13534),
    (2.0, 1.99842, 0.03815, 0.03663),
]
SLOTTED = [
    (0.25, 0.24938, 0.19519, 0.19470),
    (0.5, 0.49751, 0.30479, 0.30327),
    (1.0, 0.99007, 0.37158, 0.36788),
    (2.0, 1.96053, 0.27616, 0.27067),
]


@pytest.mark.parametrize(("g_arr", "g_n", "s_n", "s_inf"), PURE)
def test_pure_aloha(g_arr, g_n, s_n, s_inf):
    G, S = aloha_pure_finite(N, g_arr / (N * T), T)
    assert (G, S) == (pytest.approx(g_n, abs=5e-6), pytest.approx(s_n, abs=5e-6))
    assert aloha_pure(g_arr) == pytest.approx(s_inf, abs=5e-6)


@pytest.mark.parametrize(("g_arr", "g_n", "s_n", "s_inf"), SLOTTED)
def test_slotted_aloha(g_arr, g_n, s_n, s_inf):
    G, S = aloha_slotted_finite(N, g_arr / (N * T), T)
    assert (G, S) == (pytest.approx(g_n, abs=5e-6), pytest.approx(s_n, abs=5e-6))
    assert aloha_slotted(g_arr) == pytest.approx(s_inf, abs=5e-6)


@pytest.mark.parametrize(
    ("a", "G", "s_kt"),
    [(0.1, 0.5, 0.30661), (0.1, 1.0, 0.42988), (0.1, 2.0, 0.50873),
     (0.5, 0.5, 0.21891), (0.5, 1.0, 0.23270), (0.5, 2.0, 0.16845)],
)  # fmt: skip
def test_kleinrock_tobagi(a, G, s_kt):
    assert csma_nonpersistent(G, a) == pytest.approx(s_kt, abs=5e-6)
    assert csma_nonpersistent(1.0, 0.0) == pytest.approx(0.5)  # sensing without propagation
