"""Fixtures shared by several test modules."""

from __future__ import annotations

import os
import sys

# One BLAS thread for the suite (before numpy is imported; subprocesses inherit it): pytest
# runs one test at a time, and OpenBLAS's threads on a busy 2-core machine made the small
# complex Schur / SVD solves of designs and certificates up to 25x slower (notes/issue13.md).
# A user's own setting is kept.
if "numpy" not in sys.modules:
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import pytest  # noqa: E402

from _shootout import short_text  # noqa: E402
from amblab.cli import main  # noqa: E402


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
