"""Files that are either complete or absent: written under a temporary name, then renamed.

A crash, a full disk or Ctrl-C in the middle of a write leaves at most a hidden temporary file
(``.name.tmp-<pid>-<random>.ext``), never a half-written file under the final name. Arrays are stored
as ``.npz`` without pickles, so loading one never runs code.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import zipfile
import zlib
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from gest_drake.errors import GestDrakeError

TEMP_MARKER = ".tmp-"

# Every member of our .npz files carries this timestamp (the earliest a zip can hold), so the same
# arrays always give the same bytes: datasets can be compared and checksummed file by file.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def temp_path_for(final_path: os.PathLike | str) -> Path:
    """Returns a fresh hidden temporary path beside ``final_path`` with the same extension.

    The extension is kept because some writers (OpenCV's VideoWriter) choose the format from it.
    """
    final = Path(final_path)
    return final.with_name(f".{final.stem}{TEMP_MARKER}{os.getpid()}-{secrets.token_hex(4)}{final.suffix}")


def is_temp_path(path: os.PathLike | str) -> bool:
    """True for a name made by :func:`temp_path_for` (a leftover of an interrupted write)."""
    name = Path(path).name
    return name.startswith(".") and TEMP_MARKER in name


def _fsync_file(path: Path) -> None:
    # Flush the data to disk before the rename, so that after a power cut the final name never
    # points at an empty file. Best effort: some file systems do not support it.
    try:
        with open(path, "rb") as handle:
            os.fsync(handle.fileno())
    except OSError:
        pass


@contextlib.contextmanager
def atomic_path(final_path: os.PathLike | str) -> Iterator[Path]:
    """Yields a temporary path to write to; renames it onto ``final_path`` only if the block succeeds.

    On any exception (including KeyboardInterrupt) the temporary file is removed and the exception
    propagates; ``final_path`` is left as it was.

    Args:
        final_path: where the file should end up. Its folder must exist.

    Yields:
        A path in the same folder (so the rename is atomic), with the same extension.
    """
    final = Path(final_path)
    temp = temp_path_for(final)
    try:
        yield temp
        if not temp.exists():
            raise RuntimeError(f"nothing was written to {temp} for {final}")
        _fsync_file(temp)
        os.replace(temp, final)
    except BaseException:
        with contextlib.suppress(OSError):
            temp.unlink()
        raise


def write_json_atomic(path: os.PathLike | str, obj: Any) -> None:
    """Writes ``obj`` as indented JSON (UTF-8, trailing newline) to ``path``, atomically."""
    text = json.dumps(obj, indent=2) + "\n"
    with atomic_path(path) as temp:
        temp.write_text(text, encoding="utf-8")


def save_npz_atomic(path: os.PathLike | str, **arrays: Any) -> None:
    """Saves arrays to a compressed ``.npz`` at ``path``, atomically and reproducibly, without pickles.

    The file is what ``np.savez_compressed`` writes, except that the zip members carry a fixed
    timestamp, so the same arrays give the same bytes.

    Args:
        path: the final file name (normally ending in ``.npz``).
        **arrays: name -> array-like. Scalars become 0-d arrays.

    Raises:
        ValueError: if an array has dtype object (it could only be stored as a pickle).
    """
    converted = {name: np.asarray(value) for name, value in arrays.items()}
    for name, array in converted.items():
        if array.dtype.hasobject:
            raise ValueError(f"array {name!r} has dtype object; store numbers, booleans or strings instead")
    with atomic_path(path) as temp:
        with zipfile.ZipFile(temp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name, array in converted.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                with archive.open(info, "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, array, allow_pickle=False)


def load_npz(path: os.PathLike | str) -> dict[str, np.ndarray]:
    """Loads every array of an ``.npz`` file (never unpickling anything).

    Args:
        path: the file.

    Returns:
        name -> array, in the file's order.

    Raises:
        GestDrakeError: naming the file, if it is missing, truncated, corrupt or holds pickles.
    """
    path = Path(path)
    if not path.is_file():
        raise GestDrakeError(f"{path} does not exist")
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):  # a bare .npy holds one array, not a set
            raise ValueError("not an .npz archive")
        with archive:
            return {name: archive[name] for name in archive.files}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as error:
        raise GestDrakeError(f"{path} is truncated or corrupt ({error}); delete it and write it again") from None


@contextlib.contextmanager
def atomic_directory(final_dir: os.PathLike | str) -> Iterator[Path]:
    """Yields a fresh temporary folder beside ``final_dir``; on success it replaces ``final_dir``.

    A folder cannot be renamed over a non-empty one atomically, so an existing ``final_dir`` is first
    renamed aside and removed only once the new folder is in place: at every moment ``final_dir`` is
    either the old complete folder, absent for an instant, or the new complete one; never half-written.
    On any exception the temporary folder is removed and ``final_dir`` is left as it was.
    """
    import shutil

    final = Path(final_dir)
    if final.exists() and not final.is_dir():
        raise GestDrakeError(f"{final} exists and is not a folder")
    if not final.parent.is_dir():
        raise GestDrakeError(f"{final.parent} does not exist (cannot create {final.name} in it)")
    temp = final.with_name(f".{final.name}{TEMP_MARKER}{os.getpid()}-{secrets.token_hex(4)}")
    temp.mkdir()
    try:
        yield temp
        for path in temp.rglob("*"):
            if path.is_file():
                _fsync_file(path)
        old = None
        if final.exists():
            old = final.with_name(f".{final.name}.old{TEMP_MARKER}{os.getpid()}-{secrets.token_hex(4)}")
            os.replace(final, old)
        os.replace(temp, final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise


def read_json_object(path: Path, fmt: str, what: str, fix: str = "") -> dict:
    """Reads a gest-drake JSON file whose ``format`` field must be ``fmt``.

    Raises:
        GestDrakeError: naming ``path``: unreadable or corrupt JSON, or not a ``what``. ``fix`` is
            appended to the corruption message (e.g. "; train the model again").
    """
    try:
        value = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise GestDrakeError(f"{path} is corrupt ({error}){fix}") from None
    if not isinstance(value, dict) or value.get("format") != fmt:
        raise GestDrakeError(f"{path} is not a {what}")
    return value
