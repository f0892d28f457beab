"""An exclusive lock on a results folder while an optimisation writes it (a second ``optimize`` or ``--resume`` of
the same folder is refused; the lock of a process that has gone is detected and replaced)."""
from __future__ import annotations

import os
import socket
from pathlib import Path

from scone_py.core.errors import SconeError

LOCK_NAME = ".scone-py.lock"


def _holder(path: Path) -> tuple[int, str] | None:
    """(process id, host) written in a lock file, or None when it cannot be read."""
    try:
        pid, host = path.read_text().split()[:2]
        return int(pid), host
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # a process of another user holds that id
        return True
    return True


def holder(folder: Path) -> int | None:
    """The id of the live process on this host that holds the folder's lock, or None."""
    info = _holder(Path(folder) / LOCK_NAME)
    if info is None or info[1] != socket.gethostname() or not _alive(info[0]):
        return None
    return info[0]


class FolderLock:
    """``with FolderLock(folder):`` the folder is this process's to write; a SconeError when another live process
    holds it. A lock left by a process that has gone (killed) is replaced. Locks of another host are respected."""

    def __init__(self, folder: str | Path):
        self.path = Path(folder) / LOCK_NAME
        self.held = False

    def __enter__(self) -> FolderLock:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                info = _holder(self.path)
                here = info is not None and info[1] == socket.gethostname()
                if info is None or (here and not _alive(info[0])):  # stale: its process has gone
                    self.path.unlink(missing_ok=True)
                    continue
                raise SconeError(f"{self.path.parent} is being written by another scone-py optimize (process "
                                 f"{info[0]} on {info[1]})", None,
                                 "wait until it stops, or stop it first; then --resume the folder") from None
            with os.fdopen(fd, "w") as f:
                f.write(f"{os.getpid()} {socket.gethostname()}\n")
            self.held = True
            return self
        raise SconeError(f"cannot lock {self.path.parent}", None, f"remove {self.path} if no optimisation runs there")

    def __exit__(self, *exc) -> bool:
        if self.held:
            info = _holder(self.path)
            if info is not None and info[0] == os.getpid():
                self.path.unlink(missing_ok=True)
            self.held = False
        return False
