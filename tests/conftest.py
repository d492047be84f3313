"""Fixtures shared by several test modules."""

from __future__ import annotations

import pytest

import amblab.runner
from _example_runs import SHARED_EXAMPLES
from _shootout import short_text
from amblab.cli import main

#: the tests that read one session fixture's run, in one pytest-xdist worker (``--dist
#: loadgroup``): a session fixture is made once per worker, so these runs (xu-2017 alone:
#: two minutes) would otherwise be made by both. Module -> group; the CLI example test of
#: each example goes to its example's group.
SHARED_RUN_GROUPS = {
    "test_xu2017.py": "run-xu-2017",
    "test_okada.py": "run-okada",
    "test_kang_tsao_examples.py": "run-kang-tsao",
    "test_ross.py": "run-ross",
    "test_ross_drop.py": "run-ross-drop",
    "test_commissioning.py": "run-commissioning",
    "test_identify.py": "run-commissioning",
    "test_balance.py": "run-balancing",
    "test_shootout.py": "run-shootout",
    "test_plots_mended.py": "run-machine",
    "test_report.py": "run-machine",
}
EXAMPLE_GROUPS = {"xu-2017": "run-xu-2017", "okada-turn-on": "run-okada",
                  "okada-speeds": "run-okada", "okada-ramp": "run-okada",
                  "kang-tsao-2016-constant": "run-kang-tsao",
                  "kang-tsao-2016-varying": "run-kang-tsao", "ross-amb-rotor": "run-ross",
                  "ross-rotor-drop": "run-ross-drop",
                  "commissioning-rig": "run-commissioning", "commissioning": "run-commissioning",
                  "balancing-rotor": "run-balancing", "methods-shootout": "run-shootout"}


#: modules whose tests take minutes: collected first, so that the two xdist workers start
#: with them and share the short tests at the end (the longest first: the end of the run is
#: not one worker alone on a long test)
LONG_FIRST = ("test_readme.py", "test_kernel_files.py", "test_specialize.py", "test_xu2017.py",
              "test_okada.py", "test_commissioning.py", "test_identify.py")


def pytest_configure(config):
    # pytest-xdist registers it too; this keeps `-p no:xdist` runs free of the warning
    config.addinivalue_line("markers", "xdist_group(name): run in one xdist worker")


def pytest_collection_modifyitems(config, items):
    """Put the readers of a shared run in its xdist group (:data:`SHARED_RUN_GROUPS`)."""
    for item in items:
        if item.get_closest_marker("xdist_group"):
            continue
        group = SHARED_RUN_GROUPS.get(item.path.name)
        if item.path.name == "test_cli.py" and getattr(item, "originalname", None) == \
                "test_every_builtin_example_runs":
            name = item.callspec.params["name"]
            group = EXAMPLE_GROUPS.get(name, f"run-{name}" if name in SHARED_EXAMPLES else None)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))

    def long(item) -> bool:
        if item.path.name in LONG_FIRST:
            return True
        mark = item.get_closest_marker("xdist_group")
        return bool(mark) and mark.args[0] in {SHARED_RUN_GROUPS.get(m) for m in LONG_FIRST}

    items.sort(key=lambda item: not long(item))  # stable: the order within each part kept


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


@pytest.fixture(scope="session")
def machine_run(tmp_path_factory):
    """``amblab run`` of tests/_machine.py's MACHINE (0.3 s, two bearing planes) with its
    figures and report, once: the output directory (report and figure tests)."""
    from _machine import MACHINE

    d = tmp_path_factory.mktemp("machine")
    (d / "machine.toml").write_text(MACHINE, encoding="utf-8")
    out = d / "out"
    assert main(["run", str(d / "machine.toml"), "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="session")
def example_run(tmp_path_factory):
    """``example_run(name)``: ``amblab run --example NAME --out DIR --quiet --no-plots``, run
    once for the session, as ``(DIR, results)`` (``SHARED_EXAMPLES``, tests/_example_runs.py).

    ``results`` is the :class:`amblab.Results` the command wrote: the return value of the
    real ``amblab.runner.run`` the command called, kept on its way (the run is not replaced,
    only watched). It is the run ``amblab.run(example_text(NAME))`` makes: the CLI loads the
    example with the examples folder as ``base_dir``, which only resolves relative CSV paths,
    and these examples read no file. So the CLI example test checks DIR and the modules of
    the papers check ``results`` without simulating the example a second time."""
    done: dict[str, tuple] = {}

    def get(name: str):
        assert name in SHARED_EXAMPLES, name
        if name not in done:
            out = tmp_path_factory.mktemp("examples") / name
            seen = []
            real = amblab.runner.run

            def watched(*args, **kwargs):
                res = real(*args, **kwargs)
                seen.append(res)
                return res

            with pytest.MonkeyPatch.context() as mp:
                mp.setattr(amblab.runner, "run", watched)
                assert main(["run", "--example", name, "--out", str(out), "--quiet",
                             "--no-plots"]) == 0
            assert len(seen) == 1, "amblab run no longer calls amblab.runner.run once"
            done[name] = (out, seen[0])
        return done[name]

    return get
