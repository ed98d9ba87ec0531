"""Every file ndob writes goes through here: names, containment, atomic writes, locks.

An **output folder** (`OutputFolder`) is the folder the user named: `--out`, or the
directory given to `SimulationResult.save`, `save_figure`, `write_report`. Its own path is
the user's choice (it may pass through links); nothing *below* it is ever followed:

- every folder below it is created and opened one name at a time, relative to its parent's
  open descriptor, with `O_NOFOLLOW` (POSIX `mkdirat`/`openat`);
- every file is written as a new temporary file beside its final name (`O_CREAT | O_EXCL |
  O_NOFOLLOW`), fsynced and renamed over that name in the same folder, so a full disk or a
  kill never leaves a truncated file under its final name; on any error it is removed;
- the lock `.lock` is opened with `O_NOFOLLOW` (and `O_NONBLOCK`: a FIFO planted there is
  refused instead of blocking).

A symbolic link at a name ndob writes below the folder is **refused**, not replaced: an
`OutputError` names it and says to remove it or to choose another `--out`. A link there
points somewhere the user did not name as the output (`ln -s ../victim OUT/.lock`, a linked
`OUT/figures`), and writing through it would change that file (issue 16, item 6);
replacing it silently would discard what the link was for. Because each step is relative
to a descriptor already open, swapping a folder for a link while ndob writes does not
redirect a write either. Names given to the folder must be single plain components (no
`/`, `..` or NUL). This needs POSIX `openat` (Linux, macOS), as the lock needs `flock`.

- `check_name(name, what)`: case and scenario names become file names, so they must be
  plain identifiers (`PLAIN_NAME`: a letter or `_`, then letters, digits, `_` or `-`).
- `OutputFolder.create(path)`: create (or reuse) an output folder; `folder.sub(*names)`,
  `folder.atomic(name)` (a binary file to write), `write_bytes`, `write_text`, `rename`,
  `remove_stale_temporaries`, `lock(what)` (an exclusive `flock` on `.lock`; a second writer
  on the same folder fails at once, runs and sweeps alike).
- `atomic_write_bytes(path, data)` / `atomic_write_text(path, text)`: the one-call forms,
  with `path`'s folder as the output folder.

Every `OSError` raised while writing becomes an `OutputError` naming the path and the
cause, which the CLI prints on one line with exit status 2.
"""

from __future__ import annotations

import contextlib
import errno
import fnmatch
import os
import re
import stat
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from ndob.errors import ConfigError, OutputError

PLAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]{0,99}")
LOCK_NAME = ".lock"
STALE_PATTERN = ".*.tmp-*"

_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_DIRECTORY = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | _CLOEXEC


def check_name(name: object, what: str) -> str:
    """`name` if it is a plain identifier (see module docs), else a `ConfigError`."""
    if not isinstance(name, str) or PLAIN_NAME.fullmatch(name) is None:
        raise ConfigError(
            f"{what} {name!r} is not a plain identifier: it becomes a file name, so use a "
            "letter or '_' followed by letters, digits, '_' or '-' (at most 100 characters)"
        )
    return name


def _component(name: str) -> str:
    """`name` if it is one plain path component (names come from ndob's own code)."""
    if not name or name in (".", "..") or "/" in name or os.sep in name or "\0" in name:
        raise ConfigError(f"refusing to write {name!r}: not a single file or folder name")
    return name


def _cause(exc: OSError) -> str:
    return exc.strerror or str(exc)


def check_out_argument(value: object, what: str = "--out") -> str:
    """The text of an output-folder argument; an empty or blank one is refused (it would
    silently mean the current folder, or a default below it)."""
    text = os.fspath(value) if isinstance(value, str | os.PathLike) else value
    if not isinstance(text, str) or not text.strip():
        raise ConfigError(
            f"{what} is {value!r}: give the folder to write into, e.g. {what} out/run1"
        )
    return text


def out_argument(given: str | None, default: Path) -> Path:
    """The folder of a command's `--out`: `default` when it is not given; an empty or blank
    one is refused (it would silently mean the default or the current folder)."""
    return default if given is None else Path(check_out_argument(given))


@dataclass(frozen=True)
class OutputFolder:
    """`root` (absolute, resolved once) and the folders `parts` below it (see module docs)."""

    root: Path
    parts: tuple[str, ...] = ()

    @classmethod
    def create(cls, path: str | Path | OutputFolder) -> OutputFolder:
        """Create the folder `path` (parents too) or reuse it; refuse a file or an empty name."""
        if isinstance(path, OutputFolder):
            return path.sub()
        out = Path(check_out_argument(path, "the output folder"))
        if out.exists() and not out.is_dir():
            raise OutputError(
                f"output folder {str(out)!r} exists and is not a folder; choose another"
            )
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create output folder {str(out)!r}: {_cause(exc)}") from exc
        return cls(out.resolve())

    @property
    def path(self) -> Path:
        return self.root.joinpath(*self.parts)

    def file(self, name: str) -> Path:
        """The path of the file `name` in this folder (for messages and return values)."""
        return self.path / _component(name)

    def _link_error(self, path: Path) -> OutputError:
        return OutputError(
            f"{path} is a symbolic link; ndob never writes through a link inside its output "
            f"folder {self.root}: remove the link, or choose another --out"
        )

    def _refuse_link(self, fd: int, name: str, path: Path) -> None:
        try:
            info = os.lstat(name, dir_fd=fd)
        except FileNotFoundError:
            return
        except OSError as exc:
            raise OutputError(f"cannot inspect {str(path)!r}: {_cause(exc)}") from exc
        if stat.S_ISLNK(info.st_mode):
            raise self._link_error(path)

    @contextlib.contextmanager
    def _opened(self, create: bool = True) -> Iterator[int]:
        """A descriptor of this folder, reached from the root without following a link."""
        try:
            fd = os.open(self.root, _DIRECTORY)
        except OSError as exc:
            raise OutputError(
                f"cannot open the output folder {str(self.root)!r}: {_cause(exc)}"
            ) from exc
        try:
            for k, part in enumerate(self.parts):
                here = self.root.joinpath(*self.parts[: k + 1])
                try:
                    if create:
                        with contextlib.suppress(FileExistsError):
                            os.mkdir(part, dir_fd=fd)
                    child = os.open(part, _DIRECTORY | _NOFOLLOW, dir_fd=fd)
                except OSError as exc:
                    self._refuse_link(fd, part, here)
                    if exc.errno == errno.ENOTDIR:
                        raise OutputError(
                            f"{str(here)!r} exists and is not a folder; remove it or choose "
                            "another --out"
                        ) from None
                    raise OutputError(f"cannot create {str(here)!r}: {_cause(exc)}") from exc
                os.close(fd)
                fd = child
            yield fd
        finally:
            os.close(fd)

    def refuse_links(self, names: Iterable[str]) -> None:
        """Refuse now, before any work, if one of the `names` this folder will be written
        under is a symbolic link (the writers refuse it too, but only when they get there)."""
        with self._opened() as fd:
            for name in names:
                self._refuse_link(fd, _component(name), self.file(name))

    def sub(self, *names: str) -> OutputFolder:
        """The folder `names` below this one, created (no link followed, see module docs)."""
        folder = OutputFolder(self.root, (*self.parts, *map(_component, names)))
        with folder._opened():
            pass
        return folder

    @contextlib.contextmanager
    def atomic(self, name: str) -> Iterator[BinaryIO]:
        """A new binary file to write; on a clean exit it replaces `name` (see module docs)."""
        final = self.file(name)
        tmp = f".{name}.tmp-{os.getpid()}"
        with self._opened() as fd:
            self._refuse_link(fd, name, final)
            try:
                with contextlib.suppress(FileNotFoundError):  # left by a killed process
                    os.unlink(tmp, dir_fd=fd)
                flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC
                handle = os.fdopen(os.open(tmp, flags, 0o666, dir_fd=fd), "wb")
            except OSError as exc:
                raise OutputError(f"cannot write {str(final)!r}: {_cause(exc)}") from exc
            try:
                with handle:
                    yield handle
                    handle.flush()
                    os.fsync(handle.fileno())
                os.replace(tmp, name, src_dir_fd=fd, dst_dir_fd=fd)
            except OSError as exc:
                with contextlib.suppress(OSError):
                    os.unlink(tmp, dir_fd=fd)
                raise OutputError(f"cannot write {str(final)!r}: {_cause(exc)}") from exc
            except BaseException:
                with contextlib.suppress(OSError):
                    os.unlink(tmp, dir_fd=fd)
                raise

    def write_bytes(self, name: str, data: bytes) -> Path:
        with self.atomic(name) as handle:
            handle.write(data)
        return self.file(name)

    def write_text(self, name: str, text: str) -> Path:
        """Write `text` (UTF-8) as `name`, atomically."""
        return self.write_bytes(name, text.encode("utf-8"))

    def rename(self, name: str, new_name: str) -> Path:
        """Rename a file of this folder (a link is renamed itself, never followed)."""
        with self._opened() as fd:
            self._refuse_link(fd, new_name, self.file(new_name))
            try:
                os.replace(_component(name), new_name, src_dir_fd=fd, dst_dir_fd=fd)
            except OSError as exc:
                raise OutputError(f"cannot rename {str(self.file(name))!r}: {_cause(exc)}") from exc
        return self.file(new_name)

    def remove_stale_temporaries(self) -> None:
        """Delete temporary files that a killed writer left here (not recursive)."""
        with self._opened() as fd:
            for name in os.listdir(fd):
                if fnmatch.fnmatchcase(name, STALE_PATTERN):
                    with contextlib.suppress(FileNotFoundError, IsADirectoryError):
                        os.unlink(name, dir_fd=fd)

    @contextlib.contextmanager
    def lock(self, what: str) -> Iterator[None]:
        """Hold an exclusive lock on `.lock`; fail at once if another writer holds it."""
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            yield
            return
        path = self.file(LOCK_NAME)
        with self._opened() as fd:
            self._refuse_link(fd, LOCK_NAME, path)
            flags = os.O_WRONLY | os.O_CREAT | os.O_NONBLOCK | _NOFOLLOW | _CLOEXEC
            try:
                lock_fd = os.open(LOCK_NAME, flags, 0o666, dir_fd=fd)
            except OSError as exc:
                self._refuse_link(fd, LOCK_NAME, path)
                raise OutputError(
                    f"cannot create the lock file {str(path)!r}: {_cause(exc)}"
                ) from exc
        with os.fdopen(lock_fd, "w") as handle:
            if not stat.S_ISREG(os.fstat(lock_fd).st_mode):
                raise OutputError(f"{path} is not a regular file; remove it or use another --out")
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ConfigError(
                    f"another ndob {what} is writing {self.path}; wait for it or use another --out"
                ) from None
            yield


def output_dir(path: str | Path) -> Path:
    """Create the output folder `path` (parents too) or reuse it; refuse a file."""
    return OutputFolder.create(path).path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write `data` to `path` atomically, `path`'s folder being the output folder."""
    target = Path(path)
    return OutputFolder.create(target.parent).write_bytes(target.name, data)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write `text` (UTF-8) to `path` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def private_folder(path: str | Path) -> Path:
    """Create `path` (mode 0700) or reuse it only if this user owns it and no one else can
    write to it: code loaded from there (generated kernels) must not be anyone else's."""
    folder = Path(path)
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = folder.lstat()
    except OSError as exc:
        raise OutputError(f"cannot create the folder {str(folder)!r}: {_cause(exc)}") from exc

    if not stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{str(folder)!r} is not a folder (a symlink or a file)")
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise OutputError(f"{str(folder)!r} belongs to another user; refusing to load code from it")
    if info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise OutputError(
            f"{str(folder)!r} is writable by other users; refusing to load code from it "
            "(chmod 700 it, or set NDOB_KERNEL_DIR to a private folder)"
        )
    return folder
