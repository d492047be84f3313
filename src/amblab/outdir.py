"""Output directories: checked before any work, and where an atomic write stages its files.

Every command writes its files into a temporary directory and moves them into place at the
end (:func:`amblab.results.io.write_results`, CSV export, C code); :func:`check_outdir` tries,
before anything runs, that this will work: the location is writable (tried, not read from
the permissions), the name fits the file system, no dangling symbolic link is in the way.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

from .diskspace import full_disk_as_resource_error
from .errors import ConfigError

__all__ = ["check_outdir", "staging_parent", "usual_permissions", "MAX_OUTDIR_NAME_BYTES",
           "write_staged", "swap_files"]


def _umask() -> int:
    """The process umask (read by setting and restoring it)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def usual_permissions(path: str | os.PathLike, directory: bool = False) -> None:
    """Give a staged file (``tempfile.mkstemp`` makes 0600) or directory (``mkdtemp``: 0700)
    the permissions a plain ``open`` / ``mkdir`` would: ``0o666`` / ``0o777`` less the umask."""
    os.chmod(path, (0o777 if directory else 0o666) & ~_umask())


def _name_max(folder: Path) -> int:
    """The longest name the file system of ``folder`` accepts [bytes] (255 when unknown)."""
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):
        return 255


#: longest last part of an output directory's name [bytes]: the temporary sibling adds
#: ``.`` + ``.tmp-`` + 8 characters, and a file system allows 255 bytes per part
MAX_OUTDIR_NAME_BYTES = 200


def staging_parent(outdir: Path) -> Path:
    """Where the temporary directory of an atomic write into ``outdir`` goes: beside it, or
    inside it when ``outdir`` is on another file system than its parent (a mount point, or a
    symbolic link to a directory on another mount: a rename cannot cross file systems)."""
    if outdir.is_dir():
        try:
            if os.path.ismount(outdir) or os.stat(outdir).st_dev != os.stat(
                    outdir.parent).st_dev:
                return outdir
        except OSError:
            pass
    return outdir.parent


def check_outdir(outdir: str | os.PathLike, files: tuple[str, ...] = ()) -> Path:
    """An output directory amblab can write its results into, checked before any run.

    It may not exist yet (its nearest existing parent must then be a writable directory); if
    it exists it must be a writable directory in which the ``files`` are regular files or
    absent. Writability is tried, not assumed from permissions (root passes
    ``os.access`` on ``/proc``): a temporary directory is made where the atomic write will
    make its own, and removed. A dangling symbolic link and a name longer than
    :data:`MAX_OUTDIR_NAME_BYTES` are refused.

    Returns
    -------
    Path
        The absolute path.

    Raises
    ------
    ConfigError
        Naming ``outdir`` and what is wrong.
    """
    outdir = Path(outdir).absolute()
    try:
        if len(os.fsencode(outdir.name)) > MAX_OUTDIR_NAME_BYTES:
            raise ConfigError("outdir", str(outdir), f"a directory name of at most "
                              f"{MAX_OUTDIR_NAME_BYTES} bytes (the file system allows 255 per "
                              "name, and amblab's temporary sibling adds to it)")
        if outdir.is_symlink() and not outdir.exists():
            raise ConfigError("outdir", str(outdir), f"a directory (it is a symbolic link to "
                              f"{os.readlink(outdir)}, which does not exist)")
        exists = outdir.exists()
        if exists and not outdir.is_dir():
            raise ConfigError("outdir", str(outdir),
                              "a directory (or a path that does not exist yet), not a file")
        probe = outdir
        while not probe.exists():
            if probe.is_symlink():
                raise ConfigError("outdir", str(outdir), f"a path without dangling symbolic "
                                  f"links ({probe} points to {os.readlink(probe)})")
            probe = probe.parent
        name_max = _name_max(probe)
        for part in outdir.relative_to(probe).parts:  # the directories still to be made
            if len(os.fsencode(part)) > name_max:
                raise ConfigError("outdir", str(outdir), f"names of at most {name_max} bytes "
                                  f"(the file system's limit; {part[:40]}... has "
                                  f"{len(os.fsencode(part))})")
        if not probe.is_dir():
            raise ConfigError("outdir", str(outdir), f"a path below a directory ({probe} is "
                              "a file)")
        for name in files:
            target = outdir / name
            if exists and (target.is_dir() or (target.exists() and not target.is_file())):
                raise ConfigError("outdir", str(outdir),
                                  f"a directory where {name} can be written ({target} is not "
                                  "a regular file)")
        where = staging_parent(outdir) if exists else probe
        try:
            tried = Path(tempfile.mkdtemp(prefix=".amblab-probe-", dir=where))
        except OSError as exc:
            raise ConfigError("outdir", str(outdir), f"a writable location ({where}: "
                              f"{exc.strerror})") from None
        if exists and where != outdir:  # the files will be renamed into outdir: tried too
            try:
                os.replace(tried, outdir / tried.name)
                tried = outdir / tried.name
            except OSError as exc:
                raise ConfigError("outdir", str(outdir), f"a directory files can be moved "
                                  f"into from {where} ({exc.strerror})") from None
            finally:
                os.rmdir(tried)
        else:
            os.rmdir(tried)
    except OSError as exc:
        raise ConfigError("outdir", str(outdir), f"a usable path ({exc.strerror})") from None
    return outdir


def write_staged(outdir: Path, write: Callable[[Path], list[str]], *, tag: str = "tmp",
                 stale: Callable[[list[str]], list[str]] | None = None,
                 summary: str = "") -> list[str]:
    """Write a command's files into ``outdir`` as one step: all of them or none.

    ``write(tmp)`` writes the files into a temporary directory beside ``outdir`` (or inside
    it, :func:`staging_parent`) and returns their names; then the temporary directory becomes
    ``outdir`` by one rename when ``outdir`` does not exist, or its files replace the ones in
    place by :func:`swap_files`. A failure, an interrupt or a full disk
    (:class:`~amblab.errors.ResourceError`) leaves ``outdir`` as it was and no temporary
    directory behind.

    Parameters
    ----------
    outdir : Path
        The checked output directory (:func:`check_outdir`).
    write : callable
        ``write(tmp) -> list of file names`` written into ``tmp``.
    tag : str
        Part of the temporary directory's name (``.<outdir>.<tag>-XXXXXXXX``).
    stale : callable, optional
        ``stale(names) -> list of names`` of earlier files in ``outdir`` to remove with the
        swap (a run's figures that this run does not draw).
    summary : str
        The file moved in last (the index of the files in place), if any.

    Returns
    -------
    list of str
        The names written.
    """
    outdir.parent.mkdir(parents=True, exist_ok=True)
    tmp: Path | None = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.{tag}-",
                                             dir=staging_parent(outdir)))
    try:
        with full_disk_as_resource_error(outdir):  # a full disk: ResourceError, nothing left
            names = write(tmp)
        usual_permissions(tmp, directory=True)  # mkdtemp makes 0700; outdir may become it
        if not outdir.exists():
            os.replace(tmp, outdir)  # one atomic rename of the whole directory
            tmp = None
        else:
            swap_files(tmp, outdir, names, stale(names) if stale else [], summary=summary)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    return names


def swap_files(new: Path, outdir: Path, names: list[str], stale: list[str],
               summary: str = "summary.json") -> None:
    """Put ``new/<names>`` into ``outdir``, old results (and ``stale`` files) out, as one step.

    The files in place are first moved aside into a sibling directory; if anything fails (or
    the run is interrupted) before every new file is in place, the new ones are removed and the
    old ones moved back, so ``outdir`` holds the old files whole or the new ones whole.
    ``summary`` (the index of the files in place) is moved in last.
    """
    old = Path(tempfile.mkdtemp(prefix=f".{outdir.name}.old-", dir=new.parent))
    aside: list[str] = []
    placed: list[str] = []
    try:
        for name in dict.fromkeys([*names, *stale]):
            if (outdir / name).exists():
                os.replace(outdir / name, old / name)
                aside.append(name)
        for name in sorted(names, key=lambda n: n == summary):
            os.replace(new / name, outdir / name)
            placed.append(name)
    except BaseException:
        for name in placed:
            (outdir / name).unlink(missing_ok=True)
        for name in aside:
            os.replace(old / name, outdir / name)
        raise
    finally:
        shutil.rmtree(old, ignore_errors=True)
