"""Atomic file output: every file the toolkit writes goes to a temporary name, then is renamed."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_path", "format_bytes", "ensure_writable_dir", "read_toml", "remove_stale_temps",
           "check_output_file", "check_output_dir", "check_not_an_input", "os_reason", "made_dirs",
           "check_free_space",
           "MAX_TOML_BYTES"]


#: The largest TOML file read [bytes]: a scenario file is a few KiB; anything near this is not one.
MAX_TOML_BYTES = 1 << 20


def read_toml(path, what: str = "file") -> dict:
    """Parse a TOML file; ``ValueError`` naming the file if it cannot be read or parsed.

    Refused before reading: a folder, anything that is not a regular file (a FIFO, a device
    such as ``/dev/zero``, a socket: reading one could block or never end) and a file larger
    than :data:`MAX_TOML_BYTES`. A UTF-8 byte-order mark at the start is accepted (skipped).

    Parameters
    ----------
    path : path-like
        The file.
    what : str
        What it is, for the message.

    Returns
    -------
    dict
        The parsed tables.
    """
    import stat
    import tomllib

    try:
        st = os.stat(path)  # follows symlinks: the file read is what is checked
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({os_reason(exc)})") from None
    if stat.S_ISDIR(st.st_mode):
        raise ValueError(f"{path}: is a folder; valid: a TOML {what}")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else
                "a character device" if stat.S_ISCHR(st.st_mode) else
                "a block device" if stat.S_ISBLK(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise ValueError(f"{path}: is {kind}; valid: a regular TOML {what}")
    if st.st_size > MAX_TOML_BYTES:
        raise ValueError(f"{path}: {st.st_size} bytes is too large for a TOML {what}; valid "
                         f"size: at most {MAX_TOML_BYTES} bytes (1 MiB)")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_TOML_BYTES + 1)  # a file that grew since the stat stops here
    except OSError as exc:
        raise ValueError(f"{path}: cannot read {what} ({os_reason(exc)})") from None
    if len(raw) > MAX_TOML_BYTES:
        raise ValueError(f"{path}: too large for a TOML {what}; valid size: at most "
                         f"{MAX_TOML_BYTES} bytes (1 MiB)")
    try:
        text = raw.decode("utf-8-sig")  # a leading byte-order mark (Windows editors) is skipped
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML (not UTF-8 text: byte {exc.start})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: not valid TOML ({exc})") from None


def os_reason(exc: OSError) -> str:
    """The reason of an ``OSError`` in words, without its errno number or path: ``"no space
    left on the device"``, ``"permission denied"``, ``"file name too long"``.

    Parameters
    ----------
    exc : OSError

    Returns
    -------
    str
    """
    import errno

    words = {errno.ENOSPC: "no space left on the device",
             errno.EDQUOT: "disk quota exceeded",
             errno.EACCES: "permission denied", errno.EPERM: "operation not permitted",
             errno.ENAMETOOLONG: "file name too long",
             errno.EROFS: "read-only file system", errno.ENOENT: "no such file or folder",
             errno.ENOTDIR: "a part of the path is not a folder",
             errno.EISDIR: "is a folder", errno.EEXIST: "already exists",
             errno.EXDEV: "on another file system"}
    return words.get(exc.errno) or (exc.strerror or type(exc).__name__).lower()


def ensure_writable_dir(path) -> Path:
    """Create ``path`` (a directory) if needed; raise ``OSError`` naming it if not writable.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"output folder {str(p)!r} cannot be created: {os_reason(exc)}") from None
    if not os.access(p, os.W_OK):
        raise OSError(f"output folder {str(p)!r} is not writable")
    return p


_TMP_TAG = ".tmp"


def temp_name(target: Path, suffix: str, pid: int | None = None) -> str:
    """The pattern of a temporary file of ``target``: ``.NAME.PID.RANDOM.tmpSUFFIX``
    (hidden, beside the target; the PID says which process owns it)."""
    return f".{target.name}.{os.getpid() if pid is None else pid}."


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


def remove_stale_temps(target, suffix: str | None = None) -> list:
    """Remove temporary files of ``target`` left by a killed run (their owner process is gone);
    the paths removed.

    Parameters
    ----------
    target : path-like
        The output whose temporaries to look for.
    suffix : str, optional
        The temporaries' suffix (default the target's).

    Returns
    -------
    list of str
        The names removed.

    Examples
    --------
    >>> import tempfile, os
    >>> d = Path(tempfile.mkdtemp())
    >>> _ = (d / ".r.pdf.999999999.abc.tmp.pdf").write_text("half")
    >>> [p.name for p in remove_stale_temps(d / "r.pdf")]
    ['.r.pdf.999999999.abc.tmp.pdf']
    """
    target = Path(target)
    sfx = target.suffix if suffix is None else suffix
    folder = target.parent if str(target.parent) else Path(".")
    removed = []
    if not folder.is_dir():
        return removed
    for p in folder.glob(f".{glob_escape(target.name)}.*{_TMP_TAG}{glob_escape(sfx)}"):
        middle = p.name[len(target.name) + 2:-len(_TMP_TAG + sfx)]
        pid = middle.split(".", 1)[0]
        if pid.isdigit() and not _pid_alive(int(pid)):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                removed.append(p)
    return removed


def glob_escape(s: str) -> str:
    import glob

    return glob.escape(s)


def check_output_file(path, suffix: str, what: str = "out") -> Path:
    """Check, before any work, that ``path`` can be written as a ``suffix`` file: the right
    suffix, not an existing folder, its folder creatable and writable. ``ValueError`` naming
    ``what`` and the path otherwise.

    Parameters
    ----------
    path : path-like
        The file.
    suffix : str
        Its required suffix (``".pdf"``).
    what : str
        The option's name, for the message.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    if p.suffix.lower() != suffix:
        raise ValueError(f"{what}={str(p)!r} must end in {suffix}")
    if p.is_dir():
        raise ValueError(f"{what}={str(p)!r} is a folder; valid: a {suffix} file path")
    _check_creatable(p, p.parent if str(p.parent) else Path("."), what)
    return p


def check_not_an_input(out, inputs: dict, what: str = "out") -> None:
    """``ValueError`` if the output ``out`` is one of the ``inputs`` (``{option: path}``),
    compared as resolved paths (symlinks followed), so no command overwrites a file it reads.

    Parameters
    ----------
    out : str or Path
        The output path.
    inputs : dict
        ``{option: path or None}`` of the command's input files.
    what : str
        The output's option, for the message.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp(); p = os.path.join(d, "L.toml"); _ = open(p, "w").close()
    >>> try:
    ...     check_not_an_input(os.path.join(d, ".", "L.toml"), {"--limits": p}, "--out")
    ... except ValueError as e:
    ...     print(str(e).startswith("--out="), "is the input --limits" in str(e))
    True True
    """
    o = Path(out).resolve()
    for opt, src in inputs.items():
        if not src:
            continue
        i = Path(src).resolve()
        if o == i:
            raise ValueError(f"{what}={str(out)!r} is the input {opt}={str(src)!r}; valid: "
                             "an output path other than every input")


def format_bytes(n: float) -> str:
    """A byte count for a message.

    Parameters
    ----------
    n : float
        A number of bytes.

    Returns
    -------
    str
        Three significant digits in the largest binary unit (TiB, GiB, MiB, KiB) it reaches,
        else whole bytes (``"512 B"``).

    Examples
    --------
    >>> format_bytes(8.55e9)
    '7.96 GiB'
    """
    for unit, k in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{int(n)} B"


def check_free_space(path, need: float, what: str) -> None:
    """``OSError`` (one line naming the folder, its free space and the estimate) unless the
    nearest existing folder of ``path`` has ``need`` bytes free; checked before the work.

    Parameters
    ----------
    path : str or Path
        The output (file or folder) to be written.
    need : float
        Estimated bytes it takes.
    what : str
        What is written, for the message.
    """
    import shutil

    q = Path(path)
    while not q.exists() and q != q.parent:
        q = q.parent
    free = shutil.disk_usage(q if q.is_dir() else q.parent).free
    if free < need:
        raise OSError(f"{q}: {format_bytes(free)} free, about {format_bytes(need)} needed for "
                      f"{what}")


def check_output_dir(path, what: str = "out") -> Path:
    """Check, before any work, that ``path`` is (or can be created as) a writable folder.

    Parameters
    ----------
    path : path-like
        The folder.
    what : str
        The option's name, for the message.

    Returns
    -------
    pathlib.Path
    """
    p = Path(path)
    _check_creatable(p, p, what)
    return p


def _check_creatable(p: Path, folder: Path, what: str) -> None:
    """``ValueError`` unless ``folder`` exists as a writable folder or can be created (its
    nearest existing ancestor is a writable folder); messages name ``what`` and ``p``."""
    q = folder
    while not q.exists() and q != q.parent:
        q = q.parent
    if q.exists() and not q.is_dir():
        raise ValueError(f"{what}={str(p)!r}: its folder cannot be created: {str(q)!r} is a "
                         "file")
    if not os.access(q, os.W_OK):
        raise ValueError(f"{what}={str(p)!r}: folder {str(q)!r} is not writable")
    # make (and remove) a temporary like the one the write will make, in the nearest existing
    # folder: it finds what access() does not see (/proc, a read-only mount, a name too long)
    target = p if q == folder and p != folder else Path(q) / "x"
    try:
        fd, tmp = tempfile.mkstemp(prefix=temp_name(target, ""), suffix=_TMP_TAG, dir=q)
    except OSError as exc:
        raise ValueError(f"{what}={str(p)!r} cannot be written ({os_reason(exc)})") from None
    os.close(fd)
    os.unlink(tmp)


@contextlib.contextmanager
def made_dirs(folder):
    """Remove, if the block raises (also Ctrl-C and the CLI's SIGTERM), the folders of the
    path ``folder`` that did not exist before it and are empty, deepest first: a failed or
    interrupted command leaves no empty output folder behind.

    Parameters
    ----------
    folder : str or Path
        The output folder the block may create (with its missing parents).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> try:
    ...     with made_dirs(d / "a" / "b"):
    ...         (d / "a" / "b").mkdir(parents=True)
    ...         raise OSError("disk full")
    ... except OSError:
    ...     pass
    >>> list(d.iterdir())
    []
    """
    p = Path(folder).absolute()
    missing = []
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    try:
        yield
    except BaseException:
        for q in missing:  # deepest first
            with contextlib.suppress(OSError):
                q.rmdir()  # only if empty
        raise


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds.

    The temporary name is ``.NAME.PID.RANDOM.tmpSUFFIX``; it is removed if the block raises
    (also on ``KeyboardInterrupt`` and the CLI's SIGTERM), and a temporary left by a killed
    process (its PID gone) is removed by the next write of the same target.

    Parameters
    ----------
    path : path-like
        The target.
    suffix : str, optional
        The temporary's suffix (default the target's).

    Yields
    ------
    pathlib.Path
        The temporary path to write.

    Examples
    --------
    >>> import numpy as np, tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with atomic_path(os.path.join(d, "a.npy")) as tmp:
    ...     np.save(tmp, np.zeros(2))
    >>> sorted(os.listdir(d))
    ['a.npy']
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    with made_dirs(folder):
        ensure_writable_dir(folder)
        sfx = target.suffix if suffix is None else suffix
        remove_stale_temps(target, sfx)
        try:
            fd, tmp = tempfile.mkstemp(prefix=temp_name(target, sfx), suffix=f"{_TMP_TAG}{sfx}",
                                       dir=folder)
        except OSError as exc:
            raise OSError(f"{target}: cannot be written ({os_reason(exc)})") from None
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        try:
            yield tmp
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
            os.replace(tmp, target)
        except BaseException as exc:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            if isinstance(exc, OSError) and exc.errno is not None:  # one line naming the file
                raise OSError(f"{target}: cannot be written ({os_reason(exc)})") from None
            raise
