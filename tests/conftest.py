"""Fixtures shared by several test modules."""

from __future__ import annotations

import pytest

from _shootout import short_text
from amblab.cli import main


@pytest.fixture(scope="session")
def shootout_out(tmp_path_factory):
    """``amblab run`` of the shortened methods-shootout (tests/_shootout.py), once: its output
    directory (results.h5, summary.json; no figures)."""
    d = tmp_path_factory.mktemp("shootout")
    path = d / "methods-shootout-short.toml"
    path.write_text(short_text(), encoding="utf-8")
    out = d / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-plots"]) == 0
    return out
