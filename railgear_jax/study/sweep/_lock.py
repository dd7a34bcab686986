"""The store's lock: one process at a time writes a store; a stale lock (its process gone) is removed."""

from __future__ import annotations

import datetime as _dt
import os
import socket
import time

#: An unreadable (e.g. empty) lock younger than this may be another process's lock being
#: written; older, it is stale.
LOCK_GRACE_S = 10.0


class SweepStoreError(RuntimeError):
    """The store cannot be used: it holds another sweep, is locked, damaged or not writable."""


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="milliseconds")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class StoreLock:
    """The lock file `lock_path` of the store at `root` (a base of `Store`)."""

    # -- lock ---------------------------------------------------------------------------------------
    def acquire(self) -> list[str]:
        """Take the lock (created with its pid in one step); the stale locks removed, as text."""
        self.root.mkdir(parents=True, exist_ok=True)
        removed = []
        text = f"{os.getpid()} {socket.gethostname()} {now()}\n"
        tmp = self.root / f".lock.{os.getpid()}.tmp"
        tmp.write_text(text)
        try:
            for _ in range(3):
                try:
                    os.link(tmp, self.lock_path)  # fails if the lock exists: no clobber
                    return removed
                except FileExistsError:
                    removed.append(self._remove_stale())
            raise SweepStoreError(f"cannot take the lock {self.lock_path}: other processes keep taking it")
        finally:
            tmp.unlink(missing_ok=True)

    def _remove_stale(self) -> str:
        """Remove a lock whose process is gone (or an unreadable one past LOCK_GRACE_S); refuse a live one."""
        try:
            content = self.lock_path.read_text()
            age = time.time() - self.lock_path.stat().st_mtime
        except FileNotFoundError:
            return "lock vanished"
        try:
            pid = int(content.split()[0])
        except (ValueError, IndexError):
            pid = None
        host = content.split()[1] if pid is not None and len(content.split()) > 1 else None
        if host is not None and host != socket.gethostname():
            # a sweep's client may run on any node of a cluster: a process on another host
            # cannot be seen from here, so its lock is never judged stale
            raise SweepStoreError(
                f"{self.root} is in use by process {pid} on host {host} (lock {self.lock_path}); from {socket.gethostname()} "
                "it cannot be checked: if that sweep has stopped, delete the lock and run again"
            )
        if pid is None and age < LOCK_GRACE_S:
            raise SweepStoreError(
                f"{self.root} has an unreadable lock {self.lock_path} ({content!r}, {age:.1f} s old): another process may be "
                f"starting; if none is, delete it (it is treated as stale after {LOCK_GRACE_S:g} s)"
            )
        if pid is not None and pid != os.getpid() and _alive(pid):
            raise SweepStoreError(f"{self.root} is in use by process {pid} (lock {self.lock_path})")
        # move it aside first and check it is still the lock judged stale (another process may
        # have replaced it meanwhile); only then is it removed
        aside = self.root / f".lock.stale.{os.getpid()}.tmp"
        try:
            os.replace(self.lock_path, aside)
        except FileNotFoundError:
            return "lock vanished"
        if aside.read_text() != content:
            try:
                os.link(aside, self.lock_path)
            except FileExistsError:
                pass
            aside.unlink(missing_ok=True)
            raise SweepStoreError(f"{self.root} was locked by another process meanwhile (lock {self.lock_path})")
        aside.unlink()
        what = f"a stale lock of process {pid} (gone)" if pid is not None else f"an unreadable lock {content!r} ({age:.0f} s old)"
        return what

    def release(self) -> None:
        try:
            if self.lock_path.read_text().split()[0] == str(os.getpid()):
                self.lock_path.unlink()
        except (OSError, IndexError):
            pass
