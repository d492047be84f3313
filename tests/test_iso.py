"""Tests of amblab.analysis.iso: ISO 14839-3 sensitivity zones."""

import numpy as np
import pytest

from amblab.analysis.iso import ISO_ZONE_BOUNDARIES, db, iso_zone
from amblab.errors import ConfigError


def test_default_boundaries_match_the_standard_in_db():
    """ISO 14839-3 quotes the boundaries as 9.5, 12 and 14 dB."""
    assert ISO_ZONE_BOUNDARIES == (3.0, 4.0, 5.0)
    np.testing.assert_allclose([db(b) for b in ISO_ZONE_BOUNDARIES], [9.5, 12.0, 14.0],
                               atol=0.05)
    assert db(3.0) == pytest.approx(20 * np.log10(3.0))


@pytest.mark.parametrize(("peak_s", "zone"), [
    (1.0, "A"), (2.999, "A"), (3.0, "B"), (3.999, "B"), (4.0, "C"), (4.999, "C"),
    (5.0, "D"), (12.0, "D"), (np.inf, "D"),
])
def test_zones(peak_s, zone):
    assert iso_zone(peak_s) == zone


def test_zones_from_db_values():
    assert iso_zone(10 ** (9.0 / 20)) == "A"
    assert iso_zone(10 ** (10.0 / 20)) == "B"
    assert iso_zone(10 ** (13.0 / 20)) == "C"
    assert iso_zone(10 ** (14.5 / 20)) == "D"


def test_configurable_boundaries():
    b = (2.0, 2.5, 3.5)
    assert [iso_zone(p, b) for p in (1.9, 2.0, 3.0, 3.5)] == ["A", "B", "C", "D"]
    assert iso_zone(3.2, boundaries=[1.5, 2.0, 4.0]) == "C"
    assert iso_zone(3.2, boundaries=np.array([1.5, 2.0, 4.0])) == "C"


@pytest.mark.parametrize("bad", [(3.0, 4.0), (3.0, 4.0, 5.0, 6.0), (4.0, 3.0, 5.0),
                                 (3.0, 3.0, 5.0), (-1.0, 4.0, 5.0), (3.0, 4.0, np.inf),
                                 (3.0, np.nan, 5.0), "abc", 5.0])
def test_bad_boundaries(bad):
    with pytest.raises(ConfigError):
        iso_zone(2.0, boundaries=bad)


@pytest.mark.parametrize("bad", [np.nan, -0.1, "x", None])
def test_bad_peak(bad):
    with pytest.raises(ConfigError):
        iso_zone(bad)
