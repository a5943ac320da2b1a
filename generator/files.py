"""Writing outputs: every file of a set or none, each under its final name only when whole."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_files(files: dict, out_dir: Path) -> list:
    """Write every file or none: each goes to a temporary name first, then is renamed.

    files: name -> data, where a name may hold folders below out_dir (or be absolute) and
    data is text (written with \\n line ends), bytes, or an iterable of text or bytes
    chunks, written as they come (a long output need not be held in memory; an exception
    from it leaves nothing under any final name)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, data in files.items():
            final = out_dir / name
            final.parent.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", dir=final.parent)
            staged.append((tmp, final))
            with os.fdopen(fd, "wb") as fh:
                for chunk in ([data] if isinstance(data, (str, bytes)) else data):
                    fh.write(chunk if isinstance(chunk, bytes) else chunk.encode("utf-8"))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, final in staged:
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    return [final for _, final in staged]
