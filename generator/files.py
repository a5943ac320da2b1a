"""Writing outputs: every file of a set or none, each under its final name only when whole."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_files(files: dict, out_dir: Path) -> list:
    """Write every file or none: each goes to a temporary name first, then is renamed."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    staged = []
    try:
        for name, data in files.items():  # text (written with \n line ends) or bytes
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=out_dir)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data if isinstance(data, bytes) else data.encode("utf-8"))
            staged.append((tmp, out_dir / name))
    except BaseException:
        for tmp, _ in staged:
            os.unlink(tmp)
        raise
    for tmp, final in staged:
        os.chmod(tmp, 0o644)
        os.replace(tmp, final)
    return [final for _, final in staged]
