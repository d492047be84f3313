"""outdir.write_staged: a command's files land all together or not at all."""

from __future__ import annotations

import pytest

from amblab.outdir import write_staged


def _writer(files: dict[str, str], fail_after: int | None = None):
    def write(tmp):
        for k, (name, text) in enumerate(files.items()):
            if fail_after is not None and k == fail_after:
                raise KeyboardInterrupt  # an interrupt halfway through the files
            (tmp / name).write_text(text)
        return list(files)
    return write


def test_a_new_directory_gets_every_file(tmp_path):
    out = tmp_path / "new"
    names = write_staged(out, _writer({"a.txt": "1", "summary.json": "{}"}))
    assert names == ["a.txt", "summary.json"]
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "summary.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["new"]  # no staging directory left


def test_an_interrupt_leaves_the_old_files_whole(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "a.txt").write_text("old a")
    (out / "summary.json").write_text("old index")
    with pytest.raises(KeyboardInterrupt):
        write_staged(out, _writer({"a.txt": "new a", "b.txt": "new b"}, fail_after=1))
    assert (out / "a.txt").read_text() == "old a"
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "summary.json"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_an_existing_directory_swaps_and_drops_stale_files(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    for name in ("a.txt", "old.png", "keep.dat"):
        (out / name).write_text("old")
    write_staged(out, _writer({"a.txt": "new", "summary.json": "{}"}),
                 stale=lambda names: ["old.png"], summary="summary.json")
    assert (out / "a.txt").read_text() == "new"
    assert sorted(p.name for p in out.iterdir()) == ["a.txt", "keep.dat", "summary.json"]
