"""Output files that are written whole, under a temporary name, by one writer at a time.

:class:`OutputFile` checks a target before anything is written: its folder exists, it is not
an input of the same command, and it is either absent or a regular file that the caller allows
to be overwritten. It then creates ``<target>.partial`` exclusively and holds a lock on it while
it is written, so a second writer to the same target refuses at once. :meth:`OutputFile.commit`
moves the finished file into place with one atomic rename; until then the target is untouched.

A writer killed outright (SIGKILL, power loss) leaves ``<target>.partial`` behind: for a
recording, a torn MCAP file that ``apf-mj recover`` salvages. A later writer to the same target
refuses while that file exists, unless overwriting is allowed. (When that partial file is the
very input, as in ``apf-mj recover X.partial X``, the new one is ``<target>.<pid>.partial``.)
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: the exclusive create alone keeps a second writer out
    fcntl = None  # type: ignore[assignment]

from apf_mj.errors import InputError, check_kind

PARTIAL_SUFFIX = ".partial"
"""Appended to a target's name while it is written."""
TOO_LONG = ("the path is too long for the file system (a name in it over 255 bytes, or the "
            "whole over 4096)")
"""What is wrong with a path the system refuses as too long (``ENAMETOOLONG``)."""


class OutputError(InputError):
    """An output that must not or cannot be written."""


class OutputExists(OutputError):
    """The target exists and overwriting it was not allowed."""


class OutputBusy(OutputError):
    """Another process is writing the same target now."""


class NotRegularFile(OutputError):
    """The target exists and is not a regular file (a folder, device, pipe, socket or link)."""


class SameAsInput(OutputError):
    """The target is one of the command's inputs."""


class WriteFailed(OutputError):
    """Writing an output failed part way (a full disk, a file size limit); exit code 3."""


_CAUSES = {
    errno.ENOSPC: "the disk is full",
    errno.EFBIG: "the file is too large for the file size limit (ulimit -f)",
    errno.EDQUOT: "the disk quota is used up",
}
"""What a failed write's error number means, in words."""


FULL_BELOW = 1 << 20
"""Free space under which a failed write is put down to a full disk [bytes]."""


def write_reason(exc: BaseException, path: Path | str | None = None) -> str:
    """Why writing failed, in words: the disk is full, the file is too large, or the error.

    A library that hides the error number (the Foxglove SDK's "I/O error from writing") is
    read through the file itself: no room left on its disk, or its size at the file size
    limit, names the cause.

    Args:
        exc: The error the write raised.
        path: The file being written, to look at when ``exc`` has no error number.
    """
    number = getattr(exc, "errno", None)
    if isinstance(number, int) and number > 0:
        return _CAUSES.get(number) or os.strerror(number)
    text = str(exc).strip()
    text = text.splitlines()[0] if text else type(exc).__name__
    cause = None if path is None else _cause_on_disk(Path(path))
    return text if cause is None else f"{cause}; {text}"


def _cause_on_disk(path: Path) -> str | None:
    """The cause a full disk or a file size limit gives for a failed write to ``path``."""
    try:
        import resource

        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if limit != resource.RLIM_INFINITY and os.stat(path).st_size >= limit:
            return _CAUSES[errno.EFBIG]
    except (ImportError, OSError, ValueError):
        pass
    try:
        disk = os.statvfs(path.parent if not path.exists() else path)
    except (AttributeError, OSError):
        return None
    free = disk.f_bfree if hasattr(os, "geteuid") and os.geteuid() == 0 else disk.f_bavail
    return _CAUSES[errno.ENOSPC] if free * disk.f_frsize < FULL_BELOW else None


@contextmanager
def writing(path: Path | str, label: str = "output") -> Iterator[None]:
    """Turn an :class:`OSError` raised inside into :class:`WriteFailed` naming ``path``."""
    try:
        yield
    except OSError as exc:
        raise WriteFailed(f"{label} {path}: cannot be written ({write_reason(exc, path)})") \
            from None


def names_a_folder(text: str) -> bool:
    """Whether ``text``, given as a file's path, is by its form a folder's.

    One that ends in a separator, or ``.`` or ``..``: ``Path("run.mcap/")`` is ``run.mcap``,
    and the slash, which says "a folder", would be dropped.
    """
    return text.rstrip() != text.rstrip().rstrip("/" + os.sep) or text.strip() in (".", "..")


def partial_path(target: Path | str) -> Path:
    """Where ``target`` is written until it is finished: ``<target>.partial``."""
    target = Path(target)
    return target.with_name(target.name + PARTIAL_SUFFIX)


def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def check_target(target: Path | str, overwrite: bool = False,
                 inputs: Sequence[Path | str] = (), label: str = "output") -> Path:
    """Refuse a target that must not be written; return it as a path.

    Args:
        target: The file to write.
        overwrite: Whether an existing regular file may be replaced.
        inputs: The files the command reads; the target may be none of them.
        label: How messages name the target, e.g. ``recording``.

    Raises:
        OutputError: The folder is missing, or the target is an input, is not a regular file,
            or exists and ``overwrite`` is off.
    """
    check_kind(target, (str, os.PathLike), label)  # Path(3) is a TypeError
    target = Path(target)
    where = f"{label} {target}"
    if "\0" in str(target):  # the system refuses it (ValueError) once it is looked at
        raise OutputError(f"{label} {str(target)!r}: holds a NUL byte, which no path may")
    if target.name.endswith(PARTIAL_SUFFIX):
        # Such names are the files being written: replacing one would lose another writer's
        # output (or a stopped writer's, which `apf-mj recover` salvages).
        raise OutputError(f"{where}: a name ending in {PARTIAL_SUFFIX} is a file being "
                          "written; choose another name")
    if not target.parent.is_dir():
        above = next((p for p in target.parents if p.exists()), None)
        if above is not None and not above.is_dir():
            raise OutputError(f"{where}: {above} is a file, not a folder")
        raise OutputError(f"{where}: folder {target.parent} does not exist")
    for source in inputs:
        if _same(target, Path(source)):
            raise SameAsInput(f"{where}: is also an input of this command; not overwritten")
    try:
        mode = os.lstat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as exc:
        if exc.errno == errno.ENAMETOOLONG:
            raise OutputError(f"{where}: {TOO_LONG}") from None
        raise OutputError(f"{where}: cannot be inspected ({exc.strerror})") from None
    if stat.S_ISDIR(mode):
        raise NotRegularFile(f"{where}: is a folder")
    if not stat.S_ISREG(mode):
        kind = ("a symbolic link" if stat.S_ISLNK(mode) else "a named pipe" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket"
                if stat.S_ISSOCK(mode) else "not a regular file")
        raise NotRegularFile(f"{where}: is {kind}; only a regular file is ever replaced")
    if not overwrite:
        raise OutputExists(f"{where}: exists; not overwritten")
    return target


def file_in_the_way(folder: Path) -> Path | None:
    """The nearest of ``folder`` and the folders above it that exists, if it is no folder."""
    above = next((p for p in (folder, *folder.parents) if p.exists()), None)
    return above if above is not None and not above.is_dir() else None


def make_folder(folder: Path | str, label: str = "output folder") -> Path:
    """``folder``, made with the folders above it if missing; one that exists may hold files.

    Raises:
        OutputError: It, or a path above it, is a file; it is a link to nothing; or it cannot
            be made (no permission).
    """
    folder = Path(folder)
    where = f"{label} {folder}"
    if folder.is_symlink() and not folder.exists():  # mkdir says only "File exists"
        raise OutputError(f"{where}: is a link to {os.readlink(folder)}, which does not exist")
    above = file_in_the_way(folder)
    if above is not None:
        raise OutputError(f"{where}: is a file" if above == folder else
                          f"{where}: {above} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{where}: cannot be made ({exc.strerror})") from None
    return folder


def lock_exclusively(fd: int) -> bool:
    """Take an exclusive lock on ``fd`` without waiting; False if another process holds one."""
    if fcntl is None:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return False
    return True


class OutputFile:
    """A target being written as ``<target>.partial``, locked, and moved into place at the end.

    Attributes:
        target: The file the caller asked for.
        partial: The file being written now.
    """

    def __init__(self, target: Path | str, overwrite: bool = False,
                 inputs: Sequence[Path | str] = (), label: str = "output") -> None:
        """Check ``target`` and create its partial file, locked against other writers.

        Raises:
            OutputError: As :func:`check_target`; or another process writes the same target;
                or a stopped writer left the partial file and ``overwrite`` is off; or the
                partial file cannot be created.
        """
        self.label = label
        self.target = check_target(target, overwrite, inputs, label)
        self.partial = partial_path(self.target)
        if any(_same(self.partial, Path(source)) for source in inputs):
            # Recovering ``X.partial`` into ``X``: the input keeps its name, this one differs.
            self.partial = self.target.with_name(f"{self.target.name}.{os.getpid()}"
                                                 f"{PARTIAL_SUFFIX}")
        self._overwrite = overwrite
        self._fd: int | None = self._create()

    def _where(self) -> str:
        return f"{self.label} {self.target}"

    def _create(self) -> int:
        try:
            fd = os.open(self.partial, os.O_RDWR | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        except FileExistsError:
            return self._take_over()
        except OSError as exc:
            raise OutputError(f"{self._where()}: cannot be written ({exc.strerror})") from None
        if not lock_exclusively(fd):
            # Another writer created the same partial file a moment ago and holds it.
            os.close(fd)
            raise OutputBusy(f"{self._where()}: another process is writing it now")
        return fd

    def _take_over(self) -> int:
        """The partial file exists: busy if someone holds it, else left by a stopped writer."""
        mode = os.lstat(self.partial).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFile(f"{self._where()}: {self.partial} exists and is not a regular "
                                 "file")
        try:
            fd = os.open(self.partial, os.O_RDWR | os.O_CLOEXEC)
        except OSError as exc:
            raise OutputError(f"{self._where()}: cannot be written ({exc.strerror})") from None
        if not lock_exclusively(fd):
            os.close(fd)
            raise OutputBusy(f"{self._where()}: another process is writing it now "
                             f"({self.partial} is locked)")
        if not self._overwrite:
            os.close(fd)
            raise OutputExists(f"{self._where()}: {self.partial} was left by a writer that was "
                               "stopped; salvage or delete it first")
        os.ftruncate(fd, 0)
        return fd

    @property
    def fd(self) -> int:
        """The open descriptor of the partial file."""
        if self._fd is None:
            raise OutputError(f"{self._where()}: already closed")
        return self._fd

    def write_all(self, data: bytes) -> None:
        """Write ``data`` to the partial file and flush it to disk.

        Raises:
            WriteFailed: The write fails (disk full, I/O error); the partial file is kept.
        """
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(self.fd, view):]
            os.fsync(self.fd)
        except OSError as exc:
            raise WriteFailed(f"{self._where()}: cannot be written "
                              f"({write_reason(exc, self.partial)}); what was written is in "
                              f"{self.partial}") from None

    def commit(self) -> Path:
        """Move the finished partial file into place; return the target.

        Raises:
            OutputError: Something that must not be replaced appeared at the target meanwhile;
                the partial file is kept.
        """
        try:
            check_target(self.target, self._overwrite, (), self.label)
            os.replace(self.partial, self.target)
        except OutputError as exc:
            self.release()
            raise OutputError(f"{exc}; the output is in {self.partial}") from None
        except OSError as exc:
            self.release()
            raise OutputError(f"{self._where()}: cannot be moved into place "
                              f"({exc.strerror}); the output is in {self.partial}") from None
        self.release()
        return self.target

    def discard(self) -> None:
        """Remove the partial file: nothing is written."""
        if self._fd is not None:
            self.partial.unlink(missing_ok=True)
        self.release()

    def release(self) -> None:
        """Close the partial file and its lock, keeping it where it is; safe to call twice."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def write_whole(target: Path | str, data: bytes | str, overwrite: bool = False,
                inputs: Sequence[Path | str] = (), label: str = "output") -> Path:
    """Write ``data`` to ``target`` whole or not at all.

    A stop meanwhile (Ctrl-C, SIGTERM: a :class:`KeyboardInterrupt`) removes the partial
    file too: half of a whole is no output, and it would stop the next write without --force.

    Raises:
        OutputError: As :class:`OutputFile`.
        WriteFailed: The write fails (the partial file is removed).
    """
    output = OutputFile(target, overwrite, inputs, label)
    try:
        output.write_all(data.encode() if isinstance(data, str) else data)
    except WriteFailed as exc:
        output.discard()
        # Not "what was written is in ...": that partial file is gone now.
        reason = str(exc).split("; what was written is in")[0]
        raise WriteFailed(f"{reason}; nothing was written") from None
    except BaseException:
        output.discard()
        raise
    return output.commit()


def append_line(path: Path, line: str, label: str = "output") -> None:
    """Append ``line`` and a newline to ``path``, on disk before returning, whole or not at all.

    A write that fails part way (a full disk) is cut back off, so the file ends in its last
    whole line.

    Raises:
        WriteFailed: The line cannot be written.
    """
    data = (line + "\n").encode()
    with writing(path, label):
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_CLOEXEC, 0o644)
        try:
            size = os.fstat(fd).st_size
            try:
                view = memoryview(data)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            except OSError:
                os.ftruncate(fd, size)
                raise
        finally:
            os.close(fd)
