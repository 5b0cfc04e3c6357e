"""Files that are either complete or absent, and outputs that never destroy what a user did not ask to replace.

Writes: under a temporary name, checked whole, then renamed. A crash, a full disk or Ctrl-C in the middle
of a write leaves at most a hidden temporary file (``.name.tmp-<pid>-<8 hex>.ext``), never a half-written
file under the final name; the next run that writes beside it removes it once its process is gone
(:func:`remove_stale_temps`). A symlink is written through: its target is replaced, atomically there.
An operating-system failure (permission, read-only or full disk, ...) is a :class:`OutputError` naming the
user's path, never the temporary one. Arrays are stored as ``.npz`` without pickles, so loading one never
runs code.

Outputs, checked before any work: :func:`check_output_file` (a regular file or nothing; never a folder,
a device or a FIFO), :func:`check_input_file` (an existing, readable file) and
:func:`prepare_output_folder` (a job's folder is absent, empty, or of its own kind; replacing its own kind
needs ``force``, and a folder holding anything else is never replaced).
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import json
import os
import re
import secrets
import shutil
import stat
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from gest_drake.errors import GestDrakeError, InvalidArgument

TEMP_MARKER = ".tmp-"
# ".<stem>.tmp-<pid>-<8 hex>[.<ext>]": made by temp_path_for and atomic_directory only, so a user's file
# is never taken for one of ours.
_TEMP_NAME = re.compile(r"^\..+\.tmp-(?P<pid>[0-9]+)-[0-9a-f]{8}(\.[^.]+)?$")


class OutputError(GestDrakeError):
    """An output (or input) the operating system refused: permission, read-only or full disk, ..."""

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
    """True for a name made by :func:`temp_path_for` or :func:`atomic_directory` (ours, and only ours)."""
    return _TEMP_NAME.match(Path(path).name) is not None


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError, OverflowError):
        return True  # someone else's process, or a pid we cannot check: leave its files alone
    return True


def remove_stale_temps(folder: os.PathLike | str) -> list[Path]:
    """Removes the temporary files and folders of interrupted writes in ``folder`` (not recursively).

    Only names :func:`is_temp_path` recognises, and only those whose writing process is gone, so a
    writer at work beside us keeps its files. Best effort: what cannot be removed stays.

    Returns:
        The paths removed.
    """
    folder = Path(folder)
    removed = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for path in entries:
        match = _TEMP_NAME.match(path.name)
        if match is None or _process_alive(int(match["pid"])):
            continue
        try:
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()
            removed.append(path)
        except OSError:
            pass
    return removed


def os_error_reason(error: OSError) -> str:
    """The operating system's words for ``error`` ("No space left on device"), without any path."""
    return error.strerror or (os.strerror(error.errno) if error.errno else str(error))


def _refuse(argument: str | None, message: str) -> GestDrakeError:
    """InvalidArgument(argument, ...) so the CLI names its option, or a plain GestDrakeError."""
    return InvalidArgument(argument, message) if argument else GestDrakeError(message)


_NODE_KINDS = ((stat.S_ISREG, "a file"), (stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"))


def _kind_of_node(path: Path) -> str:
    mode = path.stat().st_mode
    return next((name for is_kind, name in _NODE_KINDS if is_kind(mode)), "not a regular file")


def write_target(path: os.PathLike | str) -> Path:
    """Where a write to ``path`` lands: the path itself, or a symlink's final target (written through)."""
    path = Path(path)
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def check_output_file(path: os.PathLike | str, argument: str | None = None,
                      suffixes: tuple[str, ...] = ()) -> Path:
    """Checks, before any work, that a file can be written at ``path``; removes stale temps beside it.

    A regular file there is replaced (atomically); a symlink is written through to its target; a folder,
    a device, a FIFO or a socket is refused, as are a missing or unwritable parent folder.

    Args:
        path: the user's output path.
        argument: the parameter naming it (e.g. "out"), so the CLI names its option; None: plain errors.
        suffixes: allowed extensions (lower case, e.g. (".png",)); empty: any.

    Returns:
        The path the write lands on (``path``, or a symlink's target).

    Raises:
        InvalidArgument (with ``argument``) or GestDrakeError: one line naming ``path`` and the problem.
    """
    given = Path(path)
    if suffixes and given.suffix.lower() not in suffixes:
        article = "an" if suffixes[0][1:2] in tuple("aefhilmnorsx") else "a"  # as the letter is spoken
        raise _refuse(argument, f"must name {article} {suffixes[0]} file, not {str(given)!r}")
    target = write_target(given)
    through = "" if target == given else f" (the target of the symlink {given})"
    if target.exists():
        if not target.is_file():
            raise _refuse(argument, f"{given} is {_kind_of_node(target)}{through}, not a regular file; "
                                    "name a file to write")
    parent = target.parent
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise _refuse(argument, f"{given} cannot be written: the folder {parent}{through} {what}")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise _refuse(argument, f"{given} cannot be written: {_access_reason(parent)}")
    remove_stale_temps(parent)
    return target


def _access_reason(folder: Path) -> str:
    # Root passes every permission bit but not a read-only mount; tell the two apart for the message.
    try:
        if os.statvfs(folder).f_flag & os.ST_RDONLY:
            return f"{folder} is on a read-only file system"
    except (OSError, AttributeError):  # no statvfs (Windows)
        pass
    return f"no permission to write in {folder}"


def check_input_file(path: os.PathLike | str, argument: str | None = None, what: str = "file") -> Path:
    """Checks that ``path`` is an existing, readable regular file (a folder says it is one).

    Raises:
        InvalidArgument (with ``argument``) or GestDrakeError: one line naming ``path``.
    """
    path = Path(path)
    if not path.exists():
        raise _refuse(argument, f"{path} does not exist")
    if path.is_dir():
        raise _refuse(argument, f"{path} is a folder, not a {what}")
    if not os.access(path, os.R_OK):
        raise _refuse(argument, f"{path} cannot be read: no permission")
    return path


def _fsync_file(path: Path) -> None:
    # Flush the data to disk before the rename, so that after a power cut the final name never
    # points at an empty file. A file system without fsync is fine; a failing disk is not.
    try:
        with open(path, "rb") as handle:
            os.fsync(handle.fileno())
    except OSError as error:
        if error.errno in (errno.ENOSPC, errno.EIO, errno.EDQUOT):
            raise


def _is_under(path, folder: Path) -> bool:
    try:
        Path(path).relative_to(folder)
        return True
    except ValueError:
        return False


def _output_error(error: OSError, final: Path, temp: Path) -> OSError | OutputError:
    """``error`` as an OutputError naming ``final`` when it concerns the temporary path (or no path)."""
    filename = error.filename
    if filename is not None and not (_is_under(filename, temp) or Path(filename) == final):
        return error  # another file's failure: the CLI names that file itself
    name = final
    if filename is not None and _is_under(filename, temp) and Path(filename) != temp:
        name = final / Path(filename).relative_to(temp)
    return OutputError(f"cannot write {name}: {os_error_reason(error)}")


class IncompleteWrite(GestDrakeError):
    """A file that was written without an error but is not whole (a video writer on a full disk)."""


@contextlib.contextmanager
def atomic_path(final_path: os.PathLike | str, verify: Callable[[Path], None] | None = None) -> Iterator[Path]:
    """Yields a temporary path to write to; renames it onto ``final_path`` only if the block succeeds.

    A symlink at ``final_path`` is written through (its target is replaced, atomically there); a folder,
    device or FIFO there is refused. On any exception (including KeyboardInterrupt) the temporary file is
    removed and the exception propagates, an OSError about the temporary file as an :class:`OutputError`
    naming ``final_path``; ``final_path`` is left as it was.

    Args:
        final_path: where the file should end up. Its folder must exist.
        verify: called with the temporary path once written; raises (any exception) if the file is not
            whole, e.g. a video whose frames do not all read back. Its failure is an :class:`IncompleteWrite`.

    Yields:
        A path in the same folder (so the rename is atomic), with the same extension.
    """
    given = Path(final_path)
    final = write_target(given)
    if final.exists() and not final.is_file():
        raise GestDrakeError(f"{given} is {_kind_of_node(final)}, not a regular file; name a file to write")
    temp = temp_path_for(final)
    try:
        try:
            yield temp
            if not temp.exists():
                raise RuntimeError(f"nothing was written to {temp} for {final}")
            if verify is not None:
                try:
                    verify(temp)
                except OSError:
                    raise
                except Exception as error:
                    raise IncompleteWrite(f"{given} was not written whole ({error}); is the disk full?") from None
            _fsync_file(temp)
            os.replace(temp, final)
        except OSError as error:
            converted = _output_error(error, given, temp)
            if converted is error:
                raise
            raise converted from None
    except BaseException:
        with contextlib.suppress(OSError):
            temp.unlink()
        raise


def write_json_atomic(path: os.PathLike | str, obj: Any) -> None:
    """Writes ``obj`` as indented JSON (UTF-8, trailing newline) to ``path``, atomically."""
    text = json.dumps(obj, indent=2) + "\n"

    def whole(temp: Path) -> None:
        if temp.read_text(encoding="utf-8") != text:
            raise ValueError("its text does not read back")

    with atomic_path(path, verify=whole) as temp:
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
    def whole(temp: Path) -> None:  # the central directory, written last, lists every array
        with zipfile.ZipFile(temp) as archive:
            if archive.namelist() != [f"{name}.npy" for name in converted]:
                raise ValueError("its arrays do not read back")

    with atomic_path(path, verify=whole) as temp:
        with zipfile.ZipFile(temp, "w", compression=zipfile.ZIP_DEFLATED) as archive:
            for name, array in converted.items():
                info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_EPOCH)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                with archive.open(info, "w", force_zip64=True) as member:
                    np.lib.format.write_array(member, array, allow_pickle=False)


def load_npz(path: os.PathLike | str, names=None) -> dict[str, np.ndarray]:
    """Loads every array of an ``.npz`` file (never unpickling anything).

    Args:
        path: the file.
        names: load only these arrays (those the file has), e.g. to skip a take's large masks; None: all.

    Returns:
        name -> array, in the file's order.

    Raises:
        GestDrakeError: naming the file, if it is missing, truncated, corrupt or holds pickles.
    """
    path = Path(path)
    if not path.is_file():
        raise GestDrakeError(f"{path} does not exist")
    if not os.access(path, os.R_OK):
        raise GestDrakeError(f"{path} cannot be read: no permission")
    try:
        archive = np.load(path, allow_pickle=False)
        if not isinstance(archive, np.lib.npyio.NpzFile):  # a bare .npy holds one array, not a set
            raise ValueError("not an .npz archive")
        with archive:
            return {name: archive[name] for name in archive.files if names is None or name in names}
    except (OSError, EOFError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as error:
        raise GestDrakeError(f"{path} is truncated or corrupt ({error}); delete it and write it again") from None


@contextlib.contextmanager
def atomic_directory(final_dir: os.PathLike | str, kind: str | None = None) -> Iterator[Path]:
    """Yields a fresh temporary folder beside ``final_dir``; on success it replaces ``final_dir``.

    A folder cannot be renamed over a non-empty one atomically, so an existing ``final_dir`` is first
    renamed aside and removed only once the new folder is in place: at every moment ``final_dir`` is
    either the old complete folder, absent for an instant, or the new complete one; never half-written.
    On any exception the temporary folder is removed and ``final_dir`` is left as it was. A symlink to a
    folder is written through. Only an empty folder or one of ``kind`` (see :data:`FOLDER_KINDS`) holding
    nothing else is ever replaced: this is the last line of defence, :func:`prepare_output_folder` the
    first (it asks for ``force``).

    Raises:
        GestDrakeError: ``final_dir`` is a file, its parent is missing, or it holds something else;
            OutputError: the operating system refused a write (named by its final path).
    """
    given = Path(final_dir)
    final = write_target(given)
    if final.exists() and not final.is_dir():
        raise GestDrakeError(f"{given} exists and is not a folder")
    if not final.parent.is_dir():
        raise GestDrakeError(f"{final.parent} does not exist (cannot create {final.name} in it)")
    if final.is_dir():
        _check_replaceable(given, final, kind)
    temp = final.with_name(f".{final.name}{TEMP_MARKER}{os.getpid()}-{secrets.token_hex(4)}")
    try:
        temp.mkdir()
    except OSError as error:
        raise OutputError(f"cannot write {given}: {os_error_reason(error)}") from None
    try:
        try:
            yield temp
            for path in temp.rglob("*"):
                if path.is_file():
                    _fsync_file(path)
            old = None
            if final.exists():
                old = final.with_name(f".{final.name}.old{TEMP_MARKER}{os.getpid()}-{secrets.token_hex(4)}")
                os.replace(final, old)
            try:
                os.replace(temp, final)
            except OSError:
                if old is not None:
                    os.replace(old, final)
                raise
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except OSError as error:
            converted = _output_error(error, given, temp)
            if converted is error:
                raise
            raise converted from None
        except GestDrakeError as error:
            # A file written atomically inside the folder names its path in the temporary folder: the
            # user knows only the final one.
            message = str(error)
            if str(temp) not in message or error.args != (message,):
                raise
            raise type(error)(message.replace(str(temp), str(given))) from None
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        raise


# ------------------------------------------------------------------------------------------ output folders

def _json_format(path: Path) -> str | None:
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return value.get("format") if isinstance(value, dict) else None


def _is_report(folder: Path) -> bool:
    try:
        value = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    return isinstance(value, dict) and "presets" in value and (folder / "report.md").is_file()


def _is_demo(folder: Path) -> bool:
    parts = {"dataset": "dataset", "model": "model", "report": "report"}
    present = [name for name in (*parts, "html") if (folder / name).exists()]
    if not present or "dataset" not in present:
        return False
    return all(FOLDER_KINDS[parts[name]].recognise(folder / name) or _is_empty(folder / name)
               for name in present if name in parts)


def _is_empty(folder: Path) -> bool:
    return folder.is_dir() and not any(not is_temp_path(path) for path in folder.iterdir())


@dataclass(frozen=True)
class FolderKind:
    """What a job's output folder looks like, so that it is told apart from a user's folder.

    Attributes:
        description: "a gest-drake model", for messages.
        recognise: folder -> True if it is one.
        holds: glob patterns of the entries such a folder holds (anything else is someone else's).
        replaced: what ``force`` replaces, for the message; None: the job adds to such a folder (resumes)
            and never replaces it.
        creates_parents: the job creates missing parent folders (else the parent must exist).
        resumable: folder -> True if it only holds what a run resumes from (an interrupted demo's
            dataset), so no ``force`` is needed.
        whole: written whole beside and renamed into place (atomic_directory), rather than written into.
    """

    description: str
    recognise: Callable[[Path], bool]
    holds: tuple[str, ...]
    replaced: str | None
    creates_parents: bool = False
    resumable: Callable[[Path], bool] = lambda folder: False
    whole: bool = False


FOLDER_KINDS: dict[str, FolderKind] = {
    "model": FolderKind("a gest-drake model", lambda f: _json_format(f / "manifest.json") == "gest-drake-model",
                        ("manifest.json", "*.npz", "knowledge.sqlite", "knowledge.sqlite-*"),
                        "the whole model, its knowledge database (knowledge.sqlite: the trajectories "
                        "trajectory mode learnt) included", whole=True),
    "report": FolderKind("a gest-drake evaluation report", _is_report,
                         ("report.md", "results.json", "timings.json", "*.png", "models", "knowledge_*.sqlite",
                          "knowledge_*.sqlite-*"),
                         "the whole report (report.md, results.json, the plots, the evaluation's knowledge "
                         "databases and the other preset's model in models/)", whole=True),
    "dataset": FolderKind("a gest-drake dataset",
                          lambda f: _json_format(f / "manifest.json") == "gest-drake-dataset",
                          ("manifest.json", "videos", "truth", "preview.png"), None, creates_parents=True),
    "demo": FolderKind("a gest-drake demo folder", _is_demo, ("dataset", "model", "report", "html"),
                       "its model (the knowledge database included), report and HTML recordings; the "
                       "dataset is kept and reused", creates_parents=True,
                       resumable=lambda f: all(not (f / name).exists() or _is_empty(f / name)
                                               for name in ("model", "report", "html"))),
}


def _listing(paths: list[Path], limit: int = 5) -> str:
    names = sorted(path.name + ("/" if path.is_dir() else "") for path in paths)
    return ", ".join(names[:limit]) + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _foreign_entries(folder: Path, kind: FolderKind) -> list[Path]:
    return [path for path in folder.iterdir() if not is_temp_path(path)
            and not any(fnmatch.fnmatchcase(path.name, pattern) for pattern in kind.holds)]


def _check_replaceable(given: Path, folder: Path, kind: str | None) -> None:
    """Refuses to replace ``folder`` unless it is empty or of ``kind`` and holds nothing else."""
    if _is_empty(folder):
        return
    spec = FOLDER_KINDS.get(kind) if kind else None
    if spec is None or not spec.recognise(folder):
        what = f"not {spec.description}" if spec else "not empty"
        raise GestDrakeError(f"{given} is {what} (it holds {_listing(list(folder.iterdir()))}); it is never "
                             "replaced: pick a new or empty folder")
    foreign = _foreign_entries(folder, spec)
    if foreign:
        raise GestDrakeError(f"{given} holds {spec.description} but also {_listing(foreign)}, which replacing it "
                             "would delete; move them away or pick another folder")


def prepare_output_folder(path: os.PathLike | str, kind: str, force: bool = False,
                          argument: str | None = "out") -> Path:
    """Checks, before any work, that a job may write its output folder at ``path``.

    The folder must be absent, empty, or of the job's ``kind`` (:data:`FOLDER_KINDS`: "model" for train,
    "report" for evaluate, "dataset", "demo"). Replacing a folder of its kind needs ``force`` (a dataset
    is never replaced, only completed), and even then a folder that also holds other files is refused. A
    folder of another kind, or holding anything else, is never touched. Stale temporary folders of an
    earlier interrupted run beside it (and in it) are removed.

    Args:
        path: the user's folder.
        kind: which job writes it.
        force: the user asked to replace a folder of this kind (``--force``).
        argument: the parameter naming the folder, so the CLI names its option.

    Returns:
        The folder to write (``path``, or a symlink's target).

    Raises:
        InvalidArgument / GestDrakeError: one line naming ``path``, what is there and what would go.
    """
    spec = FOLDER_KINDS[kind]
    given = Path(path)
    folder = write_target(given)
    if folder.exists():
        if not folder.is_dir():
            raise _refuse(argument, f"{given} is {_kind_of_node(folder)}, not a folder")
        if not os.access(folder, os.R_OK | os.W_OK | os.X_OK):
            raise _refuse(argument, f"{given} cannot be written: {_access_reason(folder)}")
        if not _is_empty(folder):
            if not spec.recognise(folder):
                raise _refuse(argument, f"{given} is not empty and not {spec.description} (it holds "
                                        f"{_listing(list(folder.iterdir()))}); pick a new or empty folder")
            if spec.replaced is not None:
                foreign = _foreign_entries(folder, spec)
                if foreign:
                    raise _refuse(argument, f"{given} holds {spec.description} but also {_listing(foreign)}, "
                                            "which replacing it would delete; move them away or pick another "
                                            "folder")
                if not force and not spec.resumable(folder):
                    raise _refuse(argument, f"{given} holds {spec.description} already; --force replaces "
                                            f"{spec.replaced}")
    ancestor = folder.absolute().parent
    if not spec.creates_parents and not ancestor.is_dir():
        raise _refuse(argument, f"{given} cannot be created: the folder {ancestor} "
                                f"{'is not a folder' if ancestor.exists() else 'does not exist'}")
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise _refuse(argument, f"{given} cannot be created: {ancestor} is a file, not a folder")
    # A folder written whole is renamed into place in its parent; the others are written into.
    if (spec.whole or not folder.is_dir()) and not os.access(ancestor, os.W_OK | os.X_OK):
        raise _refuse(argument, f"{given} cannot be written: {_access_reason(ancestor)}")
    if folder.is_dir():
        remove_stale_temps(folder)
    remove_stale_temps(folder.absolute().parent)
    return folder


def read_json_object(path: Path, fmt: str, what: str, fix: str = "") -> dict:
    """Reads a gest-drake JSON file whose ``format`` field must be ``fmt``.

    Raises:
        GestDrakeError: naming ``path``: unreadable or corrupt JSON, or not a ``what``. ``fix`` is
            appended to the corruption message (e.g. "; train the model again").
    """
    try:
        value = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as error:
        raise GestDrakeError(f"{path} cannot be read: {os_error_reason(error)}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise GestDrakeError(f"{path} is corrupt ({error}){fix}") from None
    if not isinstance(value, dict) or value.get("format") != fmt:
        raise GestDrakeError(f"{path} is not a {what}")
    return value
