"""The on-disk cache of precomputed tables (the grid methods' reference tables, the
expected-range tables): where it is, and reading and writing one table safely.

Location (`cache_dir`): a method's ``table_cache_dir`` parameter when it names a folder,
else the environment variable ``LOC_TWIN_CACHE_DIR``, else ``$XDG_CACHE_HOME/loc_twin``,
else ``~/.cache/loc_twin``. The value ``off`` (parameter or variable) keeps tables in
memory only. Clearing the cache is deleting the folder: every file is a rebuildable
table.

A file is named by its caller's key (a hash of the map's content, the table's parameters
and the code version of its builder, `code_version`), so a changed map, parameter or
builder never reads a stale file. Writes are atomic (a temporary file in the same folder,
then a rename): a reader sees a whole file or none. A file that cannot be read back
(truncated, corrupt, other arrays than expected) is reported with a warning, removed and
rebuilt; a folder that cannot be written is reported once with a warning and the table is
kept in memory only. Neither raises.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
import zipfile
from os import PathLike
from pathlib import Path

import numpy as np

CACHE_ENV = "LOC_TWIN_CACHE_DIR"
OFF = "off"  # parameter / environment value: memory only
APP_FOLDER = "loc_twin"

_unwritable: set[str] = set()  # folders already reported as unwritable


class CacheWarning(UserWarning):
    """A cache file was unreadable (rebuilt) or the cache folder unwritable (memory only)."""


def default_cache_dir() -> Path | None:
    """The folder tables are cached in when a method's parameter does not name one (None:
    ``LOC_TWIN_CACHE_DIR=off``)."""
    env = os.environ.get(CACHE_ENV, "").strip()
    if env:
        return None if env.lower() == OFF else Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / APP_FOLDER


def cache_dir(setting: str | PathLike | None) -> Path | None:
    """A method's ``table_cache_dir`` parameter -> the folder to use, or None for memory
    only: '' / None = `default_cache_dir()`, ``off`` = memory only, else that folder."""
    text = "" if setting is None else os.fspath(setting).strip()
    if not text:
        return default_cache_dir()
    return None if text.lower() == OFF else Path(text).expanduser()


def code_version(*module_files: str | PathLike) -> str:
    """Digest of the source files of a table's builder: part of every key, so changed code
    never reads a table the old code made."""
    h = hashlib.sha1()
    for f in module_files:
        h.update(Path(f).read_bytes())
    return h.hexdigest()[:16]


def load_arrays(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray] | None:
    """The arrays `names` of the cache file `path`, or None when there is none. A file that
    cannot be read whole (truncated, corrupt, a name missing) is removed with a
    CacheWarning, and None is returned: the caller rebuilds."""
    if not path.exists():
        return None
    try:
        with np.load(path, allow_pickle=False) as f:
            return {name: np.array(f[name]) for name in names}  # reading checks each member's CRC
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        discard(path, f"unreadable ({type(err).__name__}: {err})")
        return None


def discard(path: Path, why: str) -> None:
    """Remove a cache file that cannot be used, with a CacheWarning saying why."""
    warnings.warn(f"table cache file {path} is {why}: rebuilding it", CacheWarning, stacklevel=3)
    try:
        path.unlink()
    except OSError:
        pass  # the rebuilt table's write replaces it, or the folder is read-only


def save_arrays(path: Path, arrays: dict[str, np.ndarray]) -> bool:
    """Write `arrays` to `path` atomically (temporary file + rename). False, with one
    CacheWarning per folder, when the folder cannot be written: the table then lives in
    memory only."""
    folder = path.parent
    tmp = None
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.stem + ".", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
        return True
    except OSError as err:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if str(folder) not in _unwritable:
            _unwritable.add(str(folder))
            warnings.warn(f"table cache folder {folder} is not writable ({err.strerror or err}): keeping tables "
                          f"in memory only (set {CACHE_ENV} or the method's table_cache_dir to another folder)",
                          CacheWarning, stacklevel=3)
        return False


__all__ = ["CACHE_ENV", "CacheWarning", "OFF", "cache_dir", "code_version", "default_cache_dir", "discard",
           "load_arrays", "save_arrays"]
