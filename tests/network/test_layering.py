"""Layering (design §2): `etcsim.network` is numbers only, like `etcsim.estimation`."""

from tests.test_layering import violations


def test_the_network_package_imports_neither_simpy_nor_the_engine():
    assert violations(("etcsim.network",), ("simpy", "etcsim.engine")) == []
