"""Writing outputs: every file of a set or none, each under its final name only when whole.

What an output path may be, and what happens (write_paths, write_files, check_output):
  - missing or a regular file: written to a temporary file in the same folder, flushed
    and fsync'ed, then renamed over the final name (a reader sees the old file or the new
    one, never half of one); an existing file keeps its permission bits, a new one is 0644;
  - a symbolic link (relative, absolute, a chain, or dangling): followed; the link stays
    and its final target is replaced as above, in the target's own folder;
  - a character device (/dev/null, /dev/full, a terminal): written in place, no rename;
  - a FIFO, a socket, a block device or a folder: refused (FileError, status 2): a FIFO
    without a reader would block, a socket cannot be opened, a disk is not an output;
  - a symlink loop, or a parent that is not a folder: refused (status 2).
A write that fails (ENOSPC, EIO, EFBIG, permissions) raises FileError with status 1 after
every temporary file is removed: nothing half-written is left under a final name.
"""
from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path

BAD_INPUT, ENVIRONMENT = 2, 1  # console.EXIT_BAD_INPUT, EXIT_ENVIRONMENT (no import: no circle)
_REFUSED = {stat.S_IFIFO: "a FIFO (writing would wait for a reader)", stat.S_IFSOCK: "a socket",
            stat.S_IFBLK: "a block device", stat.S_IFDIR: "a folder"}


class FileError(OSError):
    """An output that cannot be written, as one line (str) with the exit status the CLIs
    give it: `status` 2 for a path of a refused kind, 1 for a write that failed."""

    def __init__(self, code: int, reason: str, filename, status: int):
        super().__init__(code, reason, str(filename))
        self.status = status

    def __str__(self):
        return f"cannot write {self.filename!r}: {self.strerror}"


def _failed(exc: OSError, path) -> FileError:
    """A failed write, named by the path as given (not a temporary name)."""
    if isinstance(exc, FileError):
        return exc
    return FileError(exc.errno or errno.EIO, exc.strerror or str(exc), path, ENVIRONMENT)


def _target(path: Path):
    """(the file to write, how, its mode or None): how is "replace" (missing or regular),
    "make" (missing, and so are some of its folders) or "in place" (a character device).
    Follows symbolic links; raises FileError for the refused kinds."""
    real = Path(os.path.realpath(path))  # every link of the chain, and the folders' links
    try:
        st = os.lstat(real)
    except FileNotFoundError:
        st = None
    except NotADirectoryError:
        raise FileError(errno.ENOTDIR, "a parent is not a folder", path, BAD_INPUT) from None
    except OSError as exc:  # ELOOP in a folder of the path (bad input), EACCES (environment)
        raise FileError(exc.errno, exc.strerror, path, BAD_INPUT if exc.errno == errno.ELOOP else ENVIRONMENT) from None
    if st is None:
        if real.parent.is_dir():
            return real, "replace", None
        if _under_a_file(real.parent):
            raise FileError(errno.ENOTDIR, "a parent is not a folder", path, BAD_INPUT)
        if os.path.islink(path):  # dangling, into a folder that is not there: not made
            raise FileError(errno.ENOENT, f"it links to {str(real)!r}, whose folder does not exist",
                            path, BAD_INPUT)
        return real, "make", None
    kind = stat.S_IFMT(st.st_mode)
    if kind == stat.S_IFLNK:  # realpath stops where the chain loops
        raise FileError(errno.ELOOP, "a loop of symbolic links", path, BAD_INPUT)
    if kind in _REFUSED:
        raise FileError(errno.EISDIR if kind == stat.S_IFDIR else errno.EINVAL,
                        f"it is {_REFUSED[kind]}; outputs are regular files or character devices",
                        path, BAD_INPUT)
    if kind == stat.S_IFCHR:
        return real, "in place", None
    return real, "replace", stat.S_IMODE(st.st_mode)


def _under_a_file(path: Path) -> bool:
    """Some existing ancestor of path is not a folder."""
    while not os.path.lexists(path):
        path = path.parent
    return not path.is_dir()


def _nearest(path: Path) -> Path:
    while not path.exists():
        path = path.parent
    return path


def check_output(path) -> Path:
    """The file that writing `path` would write (links followed), or FileError: status 2
    for a refused kind, 1 if its folder cannot be written (or made).  For a check before
    a long run; write_paths checks again."""
    real, how, _ = _target(Path(path))
    folder = real.parent if how != "make" else _nearest(real.parent)
    if how != "in place" and not os.access(folder, os.W_OK | os.X_OK):
        raise FileError(errno.EACCES, "permission denied", path, ENVIRONMENT)
    return real


def _put(fh, data):
    """data: text (UTF-8, \\n line ends), bytes, a function that writes to fh (a binary
    file object; np.savetxt and Figure.savefig take one), or an iterable of text or bytes
    chunks, written as they come: a writer may stream."""
    if callable(data):
        data(fh)
    elif isinstance(data, (str, bytes)):
        fh.write(data if isinstance(data, bytes) else data.encode("utf-8"))
    else:
        for chunk in data:
            fh.write(chunk if isinstance(chunk, bytes) else chunk.encode("utf-8"))


def _stage(real: Path, data) -> str:
    fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", dir=real.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            _put(fh, data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        os.unlink(tmp)
        raise
    return tmp


def _in_place(real: Path, data):
    # O_NONBLOCK only for the open (a serial line would wait for its carrier)
    fd = os.open(real, os.O_WRONLY | os.O_NOCTTY | os.O_NONBLOCK)
    os.set_blocking(fd, True)
    with os.fdopen(fd, "wb") as fh:
        _put(fh, data)


def write_paths(items: dict) -> list:
    """{path: data} -> the paths, written as the module docstring says: every file or none.
    All paths are checked first (FileError, status 2: nothing written); then, in the order
    given, each regular file is staged and each device written; only then is each staged
    file renamed."""
    targets, seen = [], {}
    for path in items:
        real, how, mode = _target(Path(path))
        if how != "in place" and real in seen:  # a device may take two outputs, a file not
            raise FileError(errno.EINVAL, f"the same file as {str(seen[real])!r}", path, BAD_INPUT)
        seen[real] = path
        targets.append((real, path, how, mode))
    staged = []
    try:
        for real, path, how, mode in targets:  # in order: a later output may read what an earlier one wrote
            try:
                if how == "make":
                    real.parent.mkdir(parents=True, exist_ok=True)
                if how == "in place":
                    _in_place(real, items[path])
                else:
                    staged.append((_stage(real, items[path]), real, mode))
            except OSError as exc:
                raise _failed(exc, path) from None
    except BaseException:
        for tmp, _, _ in staged:
            os.unlink(tmp)
        raise
    folders = set()
    for tmp, real, mode in staged:
        os.chmod(tmp, 0o644 if mode is None else mode)
        os.replace(tmp, real)
        folders.add(real.parent)
    for folder in sorted(folders):  # the renames themselves survive a crash
        try:
            fd = os.open(folder, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        except OSError:
            pass
    return [Path(p) for p in items]


def write_files(files: dict, out_dir: Path) -> list:
    """{name: text | bytes | writer} into out_dir (made if missing): write_paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_paths({out_dir / name: data for name, data in files.items()})
