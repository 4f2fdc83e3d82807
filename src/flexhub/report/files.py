"""Writing output files and folders so that a target is always old or new, never mixed.

* :func:`write_file` — a single file: written to a temporary file beside the *real* target
  (symlinks followed, so the rename never crosses a filesystem), given the mode an ordinary
  ``open`` would give it (the existing file's own mode, else 0666 less the umask), then
  renamed over it. A target that is not a regular file (``/dev/stdout``, a pipe) is written
  directly, since it cannot be replaced.
* :func:`publish_folder` — a folder of files: written into a fresh staging folder beside the
  real target, then swapped in by one atomic ``renameat2(RENAME_EXCHANGE)`` where the kernel
  has it (Linux), else by two renames (the target is then briefly absent, never mixed). The
  old folder's files are removed after the swap. Signals are blocked during the swap, and
  :func:`terminate_as_interrupt` turns SIGTERM into the same clean-up path as Ctrl-C.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

#: Files whose presence marks a folder as an earlier flexhub report.
REPORT_MARKERS = ("report.html", "report.md", "results.json")


class OutputError(ValueError):
    """An output path that cannot be written as asked (the message says why)."""


def _default_mode(p: Path) -> int:
    try:
        return p.stat().st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def write_file(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    try:
        st = os.stat(path)  # follows symlinks (/dev/stdout → a pipe or a terminal)
    except FileNotFoundError:
        st = None
    if st is not None and not stat.S_ISREG(st.st_mode):
        if stat.S_ISDIR(st.st_mode):
            raise OutputError(f"{str(path)!r} is a folder: it must name a file")
        with open(path, "wb") as fh:  # stdout, a pipe, a device: write through
            fh.write(data)
        return
    real = Path(os.path.realpath(path))
    if not real.parent.is_dir():
        raise OutputError(f"output folder {str(real.parent)!r} does not exist")
    mode = _default_mode(real)
    fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", dir=real.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, mode)
        os.replace(tmp, real)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def looks_like_report(folder: Path) -> bool:
    """Whether a folder is empty or holds an earlier report (so it may be replaced)."""
    entries = [e for e in folder.iterdir() if not e.name.startswith(".")]
    return not entries or any((folder / m).is_file() for m in REPORT_MARKERS)


@contextmanager
def _signals_blocked() -> Iterator[None]:
    sigs = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths (Linux renameat2 RENAME_EXCHANGE); False if unsupported."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    libc = ctypes.CDLL(name, use_errno=True)
    fn = getattr(libc, "renameat2", None)
    if fn is None:
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if rc != 0:
        err = ctypes.get_errno()
        if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: the filesystem cannot
            return False
        raise OSError(err, os.strerror(err), str(b))
    return True


def check_target(out: str | Path, force: bool = False) -> Path:
    """The real folder a report may be published to; ``OutputError`` if it may not.

    Parameters
    ----------
    out
        The target folder (followed through symlinks).
    force
        Accept a non-empty folder that does not look like an earlier report.
    """
    real = Path(os.path.realpath(out))
    if real == Path(real.anchor):
        raise OutputError(
            f"--out {str(out)!r} is the filesystem root: name a folder for the report"
        )
    if real.exists() and not real.is_dir():
        raise OutputError(f"--out {str(out)!r} is a file: it must name a folder")
    if real.is_dir() and not force and not looks_like_report(real):
        raise OutputError(
            f"--out {str(out)!r} is a non-empty folder that does not hold an earlier report "
            f"(no {' or '.join(REPORT_MARKERS)}): choose another folder, or pass --force"
        )
    return real


def publish_folder(
    out: str | Path, write: Callable[[Path], Any], force: bool = False
) -> tuple[Path, Any]:
    """Build a folder with ``write(stage)`` and put it at ``out`` in one step.

    Parameters
    ----------
    out
        The target folder (followed through symlinks).
    write
        Fills the staging folder it is given; its return value is passed back.
    force
        Replace a non-empty folder that does not look like an earlier report.

    Returns
    -------
    (path, value)
        The real target and what ``write`` returned.
    """
    real = check_target(out, force)
    real.parent.mkdir(parents=True, exist_ok=True)
    if not os.access(real.parent, os.W_OK) and real.is_dir():
        return real, _publish_in_place(real, write)
    stage = Path(tempfile.mkdtemp(prefix=f".{real.name}.", dir=real.parent))
    try:
        value = write(stage)
        os.chmod(stage, 0o777 & ~_umask())
        with _signals_blocked():
            if not real.exists():
                os.rename(stage, real)
            elif not _exchange(stage, real):
                old = Path(tempfile.mkdtemp(prefix=f".{real.name}.old.", dir=real.parent))
                os.rename(real, old / "x")
                os.rename(stage, real)
                stage = old  # removed below
    finally:
        _remove(stage)
    return real, value


def _publish_in_place(real: Path, write: Callable[[Path], Any]) -> Any:
    """The parent is read-only: stage inside the target and rename file by file."""
    stage = Path(tempfile.mkdtemp(prefix=".stage.", dir=real))
    try:
        value = write(stage)
        with _signals_blocked():
            for f in sorted(stage.iterdir()):
                os.replace(f, real / f.name)
    finally:
        _remove(stage)
    return value


def _remove(path: Path) -> None:
    """Remove a staging folder completely, even if a signal lands meanwhile.

    Blocking the signals is not enough: one that arrived just before has already tripped
    Python's flag, and its handler raises at the next bytecode, which may be inside
    ``rmtree`` (that left the old report, moved aside by the swap, behind). The interrupt is
    held until the folder is gone, then raised.
    """
    pending: BaseException | None = None
    while True:
        try:
            with _signals_blocked():
                if path.exists():
                    shutil.rmtree(path, ignore_errors=True)
            break
        except KeyboardInterrupt as exc:
            pending = exc
    if pending is not None:
        raise pending


def _umask() -> int:
    u = os.umask(0)
    os.umask(u)
    return u


def terminate_as_interrupt() -> None:
    """Make SIGTERM raise KeyboardInterrupt, so it takes the clean-up path of Ctrl-C."""

    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, handler)


def dumps(data: Any, indent: int | None = None) -> str:
    """Strict JSON (RFC 8259): a value that is not finite becomes ``null``.

    Strict parsers refuse ``Infinity`` and ``NaN``. Where any value was replaced, the object
    gets ``"null_means"``, which says so: at a pole a transfer function is complex infinity.
    """
    replaced = False

    def clean(v: Any) -> Any:
        nonlocal replaced
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x) for x in v]
        if hasattr(v, "tolist") and not isinstance(v, str):
            return clean(v.tolist())
        if isinstance(v, float) and not (v == v and abs(v) != float("inf")):
            replaced = True
            return None
        return v

    out = clean(data)
    if replaced and isinstance(out, dict):
        out["null_means"] = "not a finite number: infinite at a pole, or undefined"
    return json.dumps(out, indent=indent, allow_nan=False)
