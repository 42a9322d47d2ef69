"""Where analyser keeps what it computes once per robot, and how it writes files safely."""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import tempfile
import zipfile
from functools import lru_cache
from pathlib import Path

import numpy as np

__all__ = ["cache_dir", "source_version", "atomic_write_bytes", "atomic_copy", "atomic_write_text", "save_npz_atomic"]


def cache_dir() -> Path:
    """ANALYSER_CACHE, else $XDG_CACHE_HOME/analyser, else ~/.cache/analyser."""
    root = os.environ.get("ANALYSER_CACHE")
    if root:
        return Path(root)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "analyser"


@lru_cache(maxsize=1)
def source_version() -> str:
    """A hash of analyser's own source files: the part of a cached result's key that changes with
    any of the code that computed it (a result cached by an older analyser is computed again)."""
    return tree_hash(Path(__file__).resolve().parents[1])


def tree_hash(root: Path) -> str:
    """A hash of the names and contents of the .py and .js files under ``root``."""
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".js") and "__pycache__" not in p.parts):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


def _process_umask() -> int:
    """The process's umask, read once at import: reading it means setting it (os.umask), and
    between the two calls another thread's files would get umask 0 (the CLI saves the cache in
    a thread while it writes the figures)."""
    umask = os.umask(0)
    os.umask(umask)
    return umask


_UMASK = _process_umask()


def _replace_atomically(path: Path, fill) -> None:
    """Write a temporary file beside ``path`` with ``fill(file)``, flush it to disk, give it the
    permissions of any new file, and move it onto ``path``: a reader sees the old file or the
    new one, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as fh:
            fill(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; a result file is as readable as any other
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that a reader sees the old file or the new one, never half."""
    _replace_atomically(path, lambda fh: fh.write(data))


def atomic_copy(src: Path, dst: Path) -> None:
    """Copy the file ``src`` to ``dst`` atomically (as `atomic_write_bytes`)."""
    def fill(fh):
        with open(src, "rb") as source:
            shutil.copyfileobj(source, fh, 1 << 22)
    _replace_atomically(dst, fill)


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: Path, value) -> None:
    atomic_write_text(path, json.dumps(value, indent=2, sort_keys=False) + "\n")


def save_npz_atomic(path: Path, **arrays) -> None:
    """The arrays as an .npz file (deflate level 1: big label arrays compress well and fast), written
    atomically; np.load reads it."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, value in arrays.items():
            with zf.open(f"{name}.npy", "w", force_zip64=True) as fh:
                np.lib.format.write_array(fh, np.asanyarray(value), allow_pickle=False)
    atomic_write_bytes(path, buf.getvalue())
