"""Atomic, durable writes: the one way vibrobox puts a file or a directory on disk.

How it works:

- A file is written under a temporary name in its own directory, flushed and fsynced, then
  renamed over the final name, and the directory is fsynced so that the rename itself survives
  a crash. A reader sees the old file or the new one, never half of one.
- A directory (a run's results, a sweep point) is filled under a temporary name beside its
  final place, every file in it fsynced, then renamed into place (:func:`replace_dir`); an
  old directory of that name is moved aside first and removed only once the new one is there.
- Every file is created with mode ``0o666 & ~umask`` and every directory with
  ``0o777 & ~umask``, as ``open`` and ``mkdir`` would: colleagues in a shared group directory
  read the results as they read any other file of the user. (``tempfile.mkstemp`` and
  ``mkdtemp`` would make them 0600 and 0700.)
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

__all__ = [
    "atomic_path",
    "dir_mode",
    "file_mode",
    "fsync_dir",
    "fsync_tree",
    "make_dirs",
    "replace_dir",
    "temp_dir",
    "write_bytes",
    "write_text",
    "write_with",
]


def _umask() -> int:
    # The only way to read the umask is to set it; set it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode of a new file under the current umask."""
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """The mode of a new directory under the current umask."""
    return 0o777 & ~_umask()


def _temp_name(final: Path, kind: str) -> Path:
    return final.with_name(f".{final.name}.{kind}-{secrets.token_hex(4)}")


def fsync_dir(path: str | Path) -> None:
    """Make the entries of directory ``path`` (creations, renames) durable."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


#: Threads that fsync the files of a directory at once: the file system commits its journal
#: once for all of them instead of once per file (a point's eight files: about 3 ms instead of
#: 30 on ext4).
FSYNC_THREADS = 8
_fsync_pool: tuple[int, ThreadPoolExecutor] | None = None


def _pool() -> ThreadPoolExecutor:
    global _fsync_pool
    # A pool made before a fork has no threads in the child: each process makes its own.
    if _fsync_pool is None or _fsync_pool[0] != os.getpid():
        _fsync_pool = (os.getpid(), ThreadPoolExecutor(FSYNC_THREADS,
                                                       thread_name_prefix="vibrobox-fsync"))
    return _fsync_pool[1]


def fsync_tree(root: str | Path) -> None:
    """fsync every file and directory under ``root`` (before it is renamed into place); the
    files at once, from :data:`FSYNC_THREADS` threads, then the directories."""
    root = Path(root)
    files: list[Path] = []
    dirs: list[str] = []
    for here, _dirs, names in os.walk(root):
        files.extend(Path(here) / name for name in names)
        dirs.append(here)
    if len(files) > 1:
        for _ in _pool().map(_fsync_file, files):
            pass
    else:
        for path in files:
            _fsync_file(path)
    for here in reversed(dirs):
        fsync_dir(here)


def make_dirs(path: str | Path) -> Path:
    """``mkdir -p`` (new directories follow the umask, as ``os.makedirs`` does)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    return path


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; on a clean exit it is fsynced and renamed
    over ``path`` (and the directory fsynced), on an error it is removed.

    The temporary file exists already (empty, mode ``0o666 & ~umask``) when the block starts;
    writers that truncate and rewrite it (pandas, pyarrow) keep its mode.
    """
    final = Path(path)
    make_dirs(final.parent)
    tmp = _temp_name(final, "tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    os.close(fd)
    try:
        yield tmp
        _fsync_file(tmp)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_dir(final.parent)


def write_with(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Atomically create ``path`` by calling ``write(temporary_path)``."""
    with atomic_path(path) as tmp:
        write(tmp)
    return Path(path)


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Atomically replace ``path`` with ``data``."""
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        f.write(data)
    return Path(path)


def write_text(path: str | Path, text: str) -> Path:
    """Atomically replace ``path`` with ``text`` (UTF-8)."""
    return write_bytes(path, text.encode("utf-8"))


def temp_dir(final: str | Path) -> Path:
    """A new empty directory beside ``final`` (mode ``0o777 & ~umask``) to fill and then hand
    to :func:`replace_dir`."""
    final = Path(final)
    make_dirs(final.absolute().parent)
    while True:
        tmp = _temp_name(final.absolute(), "tmp")
        try:
            os.mkdir(tmp, 0o777)
        except FileExistsError:
            continue
        return tmp


def replace_dir(tmp: str | Path, final: str | Path) -> None:
    """Rename the finished directory ``tmp`` to ``final``, replacing an old ``final`` if there
    is one, so that ``final`` is never seen half-written (the old one is restored if the
    rename fails). Everything in ``tmp`` is fsynced first."""
    tmp, final = Path(tmp), Path(final)
    fsync_tree(tmp)
    parent = final.absolute().parent
    if not final.exists():
        os.rename(tmp, final)
        fsync_dir(parent)
        return
    old = _temp_name(final.absolute(), "old")
    os.rename(final, old)
    try:
        os.rename(tmp, final)
    except BaseException:
        os.rename(old, final)
        raise
    fsync_dir(parent)
    shutil.rmtree(old, ignore_errors=True)
