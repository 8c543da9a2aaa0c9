"""Atomic file output: every file the toolkit writes goes to a temporary name, then is renamed."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "ensure_writable_dir", "read_toml"]


def read_toml(path, what: str = "file") -> dict:
    """Parse a TOML file; ``ValueError`` naming the file if it cannot be read or parsed."""
    import tomllib

    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({exc.strerror})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML ({exc})") from None


def ensure_writable_dir(path) -> Path:
    """Create ``path`` (a directory) if needed; raise ``OSError`` naming it if not writable."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"output folder {str(p)!r} cannot be created: {exc.strerror}") from None
    if not os.access(p, os.W_OK):
        raise OSError(f"output folder {str(p)!r} is not writable")
    return p


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "a.npy")) as tmp:
    ...     np.save(tmp, np.zeros(2))
    >>> os.path.exists(os.path.join(d, "a.npy"))
    True
    """
    target = Path(path)
    ensure_writable_dir(target.parent if str(target.parent) else ".")
    sfx = target.suffix if suffix is None else suffix
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{sfx}", dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
