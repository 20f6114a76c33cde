import pytest

import tirering as tr


@pytest.fixture(scope="session")
def tire() -> tr.Tire:
    return tr.Tire.paper_205_55r16()


@pytest.fixture(scope="session")
def undamped(tire: tr.Tire) -> tr.Tire:
    return tire.replace(c_u=0.0, c_v=0.0)
