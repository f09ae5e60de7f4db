"""The case lock: one process at a time owns a case directory (docs/cluster.md).

The lock is the file `<case dir>/fosc.lock`, a JSON record of its owner: host, pid (and the
pid's start time, against pid reuse), the solver processes it started, when it took the lock,
and a lease the owner renews from a background thread (every lease / 6 s). Another process may
take the lock over only when the record is stale:

- on the same host: no recorded process is alive any more (a killed worker, a crashed run);
  this is exact and immediate;
- on another host: the lease has expired (a node that died or lost the shared filesystem).

Why no flock/fcntl: advisory locks are not reliable across NFS clients, and a lock held by a
dead node may never be released. Every step here uses operations that are atomic on a local
filesystem and on NFSv3+: `link()` to create the lock file only if it does not exist (the file
is complete before it becomes visible), `rename()` to move a stale one out of the way, and a
per-record breaker file (also created by `link()`) so that only one process breaks a given
stale record. Assumptions, stated in docs/cluster.md: the clocks of the hosts agree to well
within the lease (NTP), a hostname names one pid namespace, and a live owner is never paused
for longer than its lease (a paused owner finds its lock gone when it wakes, marks it lost, and
run_case then refuses to write results).

Every acquisition, takeover, loss and release is appended to `<case dir>/events.log`.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import threading
import time
import uuid
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from fosc.errors import FoscError

LOCK_NAME = "fosc.lock"
EVENTS_NAME = "events.log"
DEFAULT_LEASE = 60.0  # seconds; refreshed every lease / 6
BREAKER_MAX_AGE = 3600.0  # breaker files older than this are removed on release

_current = threading.local()
_held: set["CaseLock"] = set()  # the locks this process holds (to stop their solvers on Ctrl-C)
_held_guard = threading.Lock()


def _utc(t: float | None = None) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(time.time() if t is None else t))


def _proc_start(pid: int) -> tuple[int | None, str]:
    """(start time in clock ticks since boot, state letter) of a process, from /proc."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None, ""
    rest = stat[stat.rindex(")") + 2:].split()  # fields after "pid (comm)"
    return int(rest[19]), rest[0]


def signal_process(pid: int, start: int | None, sig: int) -> bool:
    """Send sig to pid only if it still is the process that started at `start` (_proc_start);
    True if sent. A recorded pid outlives its process and is handed out again when the pids
    wrap (32768 here, threads count too), so a bare os.kill of an old record may hit anything.
    Through a pidfd, the process checked is the process signalled."""
    try:
        fd = os.pidfd_open(pid)
    except ProcessLookupError:
        return False
    except (AttributeError, OSError):  # no pidfd (not Linux >= 5.3): check, then signal
        fd = None
    try:
        if not process_alive(pid, start):
            return False
        if fd is None:
            os.kill(pid, sig)
        else:
            signal.pidfd_send_signal(fd, sig)
        return True
    except ProcessLookupError:
        return False
    finally:
        if fd is not None:
            os.close(fd)


def process_alive(pid: int, start: int | None = None) -> bool:
    """True if pid runs (not a zombie) and, when known, is the same process (same start time)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, owned by someone else
    started, state = _proc_start(pid)
    if state in ("Z", "X"):  # killed and not yet reaped: it does nothing any more
        return False
    return start is None or started is None or started == start


@dataclass(frozen=True)
class LockRecord:
    token: str
    host: str
    pid: int
    pid_start: int | None
    started: str
    expires: float  # epoch seconds, by the owner's clock
    lease: float
    owner: str = "fosc"
    children: tuple[tuple[int, int | None], ...] = ()

    def describe(self) -> str:
        return f"{self.owner} (pid {self.pid} on {self.host}, since {self.started})"

    def stale_reason(self, host: str, now: float | None = None) -> str | None:
        """Why this record no longer owns the case, or None while it does."""
        if host == self.host:
            procs = [(self.pid, self.pid_start), *self.children]
            if any(process_alive(pid, start) for pid, start in procs):
                return None
            return f"pid {self.pid} on {self.host} is gone"
        now = time.time() if now is None else now
        if now > self.expires:
            return f"its lease expired {now - self.expires:.0f} s ago"
        return None

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str) -> "LockRecord":
        data = json.loads(text)
        data["children"] = tuple(tuple(c) for c in data.get("children", ()))
        return cls(**data)


def read_record(path: Path) -> LockRecord | None:
    """The record at path; None if there is none. A file that is not a record (written by
    something else) counts as held until it is older than a default lease."""
    try:
        text = path.read_text()
        st = path.stat()
    except FileNotFoundError:
        return None
    try:
        return LockRecord.from_json(text)
    except (ValueError, TypeError, KeyError):
        return LockRecord(token=f"foreign-{st.st_ino}-{st.st_mtime_ns}", host="?", pid=-1, pid_start=None,
                          started=_utc(st.st_mtime), expires=st.st_mtime + DEFAULT_LEASE,
                          lease=DEFAULT_LEASE, owner=f"an unreadable {path.name}")


class LockLost(FoscError):
    """The lease ran out while the owner was paused and another process took the case."""

    def __init__(self, message: str):
        super().__init__(message, "the other process computes the case; its results are the ones kept",
                         exit_code=4)


@dataclass(eq=False)
class CaseLock:
    """`with CaseLock(case_dir) as lock:` or acquire(wait=...) / release()."""

    directory: Path
    lease: float = DEFAULT_LEASE
    owner: str = "fosc"
    host: str = field(default_factory=socket.gethostname)

    def __post_init__(self):
        self.directory = Path(self.directory)
        self.path = self.directory / LOCK_NAME
        self.token = uuid.uuid4().hex
        self.pid = os.getpid()
        self.pid_start = _proc_start(self.pid)[0]
        self.started = ""
        self.children: list[tuple[int, int | None]] = []
        self.holder: LockRecord | None = None  # who had it when acquire gave up
        self.lost = threading.Event()
        # set by interrupt_solvers: the work under this lock is being stopped, so no further
        # solver starts under it and a solver's exit is an interruption, not a failure
        self.interrupted = threading.Event()
        self._held = False
        self._outer: CaseLock | None = None
        self._mutex = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # --- public ---------------------------------------------------------------------------
    def acquire(self, wait: float | None = None, poll: float = 0.5,
                on_wait: Callable[[LockRecord], None] | None = None) -> bool:
        """Take the lock; wait at most `wait` s (None: as long as it takes, 0: not at all).
        on_wait(holder) is called once if the case is busy. False if still busy at the end."""
        deadline = None if wait is None else time.monotonic() + max(0.0, wait)
        announced = False
        self.directory.mkdir(parents=True, exist_ok=True)
        while True:
            holder = self._try_once()
            if holder is None:
                self._held = True
                self._outer = getattr(_current, "lock", None)  # a group's lock around a case's
                _current.lock = self
                with _held_guard:
                    _held.add(self)
                self._stop.clear()
                self._thread = threading.Thread(target=self._renew_loop, name=f"lease {self.path}",
                                                daemon=True)
                self._thread.start()
                return True
            self.holder = holder
            if deadline is not None and time.monotonic() >= deadline:
                return False
            if on_wait is not None and not announced:
                on_wait(holder)
                announced = True
            time.sleep(poll if deadline is None else max(0.0, min(poll, deadline - time.monotonic())))

    def release(self) -> None:
        if not self._held:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        with self._mutex:
            self._held = False
            self.interrupted.clear()  # a new acquire of this object starts unmarked
            if getattr(_current, "lock", None) is self:
                _current.lock = self._outer
            with _held_guard:
                _held.discard(self)
            # rename first, then look: never unlink a record that is not ours
            grave = self.directory / f".{LOCK_NAME}.release-{self.token}"
            try:
                os.rename(self.path, grave)
            except FileNotFoundError:
                return
            rec = read_record(grave)
            if rec is not None and rec.token != self.token:
                _link_quietly(grave, self.path)
            else:
                self._event("released" if not self.lost.is_set() else "released (after losing it)")
            grave.unlink(missing_ok=True)
        self._clean_breakers()

    def add_child(self, pid: int) -> None:
        """A process started on the owner's behalf (the solver): the lock stays held while it
        lives, even if the owner itself was killed."""
        self.children.append((pid, _proc_start(pid)[0]))
        self._renew()

    def check(self) -> None:
        if self.lost.is_set():
            rec = read_record(self.path)
            raise LockLost(f"{self.directory.name}: the case lock was taken over by "
                           f"{rec.describe() if rec else 'another process'} while this one was paused")

    def __enter__(self) -> "CaseLock":
        self.acquire()
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    # --- internals ------------------------------------------------------------------------
    def _record(self) -> LockRecord:
        return LockRecord(token=self.token, host=self.host, pid=self.pid, pid_start=self.pid_start,
                          started=self.started, expires=time.time() + self.lease, lease=self.lease,
                          owner=self.owner, children=tuple(self.children))

    def _write_tmp(self) -> Path:
        tmp = self.directory / f".{LOCK_NAME}.{self.token}.tmp"
        with open(tmp, "w") as fh:
            fh.write(self._record().to_json())
            fh.flush()
            os.fsync(fh.fileno())
        return tmp

    def _try_once(self) -> LockRecord | None:
        """None if we now hold the lock, else the record of the holder."""
        self.started = _utc()
        tmp = self._write_tmp()
        try:
            for _ in range(3):  # at most: link fails, break a stale record, link again
                try:
                    os.link(tmp, self.path)
                    self._event("acquired")
                    return None
                except FileExistsError:
                    pass
                except OSError:  # NFS: a retried link may report an error although it worked
                    if tmp.stat().st_nlink == 2:
                        self._event("acquired")
                        return None
                    raise
                holder = read_record(self.path)
                if holder is None:
                    continue  # released just now
                reason = holder.stale_reason(self.host)
                if reason is None or not self._break(holder, tmp, reason):
                    return holder
            return read_record(self.path) or self._record()
        finally:
            tmp.unlink(missing_ok=True)

    def _break(self, stale: LockRecord, tmp: Path, reason: str) -> bool:
        """Move a stale record out of the way; only one process may break a given record."""
        breaker = self.directory / f".{LOCK_NAME}.break-{stale.token}"
        try:
            os.link(tmp, breaker)
        except FileExistsError:
            return False  # another process is breaking (or broke) this record
        grave = self.directory / f".{LOCK_NAME}.stale-{stale.token}"
        try:
            os.rename(self.path, grave)
        except FileNotFoundError:
            return True
        moved = read_record(grave)
        if moved is not None and moved.token != stale.token:  # it changed in between: put it back
            _link_quietly(grave, self.path)
            grave.unlink(missing_ok=True)
            return False
        grave.unlink(missing_ok=True)
        self._event(f"took over from {stale.describe()}: {reason}")
        return True

    def _renew(self) -> None:
        with self._mutex:
            if not self._held or self.lost.is_set():
                return
            rec = read_record(self.path)
            if rec is None or rec.token != self.token:
                self.lost.set()
                self._event(f"lost the lock to {rec.describe() if rec else 'nobody (file removed)'}")
                return
            tmp = self._write_tmp()
            os.replace(tmp, self.path)

    def _renew_loop(self) -> None:
        while not self._stop.wait(self.lease / 6.0):
            try:
                self._renew()
            except OSError:  # a hiccup of the filesystem: try again at the next tick
                pass

    def _event(self, what: str) -> None:
        line = f"{_utc()} {self.host} pid {self.pid} ({self.owner}): {what}\n"
        try:
            with open(self.directory / EVENTS_NAME, "a") as fh:
                fh.write(line)
        except OSError:
            pass

    def _clean_breakers(self) -> None:
        now = time.time()
        for p in self.directory.glob(f".{LOCK_NAME}.break-*"):
            try:
                if now - p.stat().st_mtime > BREAKER_MAX_AGE:
                    p.unlink()
            except OSError:
                pass


def _link_quietly(src: Path, dst: Path) -> None:
    try:
        os.link(src, dst)
    except FileExistsError:
        pass


def owner_name() -> str:
    """How the lock file and events.log name this process: the Slurm job and Dask worker it
    runs in, else the fosc command."""
    import sys

    parts = []
    if os.environ.get("SLURM_JOB_ID"):
        parts.append(f"slurm job {os.environ['SLURM_JOB_ID']}")
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            parts.append(f"dask worker {get_worker().address}")
        except ValueError:  # not in a worker
            pass
    if not parts and Path(sys.argv[0]).name == "fosc" and len(sys.argv) > 1:
        parts.append(f"fosc {sys.argv[1]}")
    return ", ".join(parts) or "fosc"


def held_locks() -> list[CaseLock]:
    with _held_guard:
        return list(_held)


def interrupt_solvers() -> int:
    """Stop the work of the cases this process holds: each lock is marked interrupted (its thread
    starts no further solver, interrupt_requested) and its running solvers get SIGTERM (their
    runs write the partial histories and release the locks); how many were signalled. SIGTERM,
    not SIGINT: a solver started from a script's background job (`fosc sweep ... &`) inherits
    SIGINT ignored and ran on (found 2026-12-24). A recorded solver that has ended already is
    left alone (signal_process)."""
    n = 0
    for lock in held_locks():
        lock.interrupted.set()
        for pid, start in list(lock.children):
            n += signal_process(pid, start, signal.SIGTERM)
    return n


def interrupt_requested() -> bool:
    """Whether the case lock this thread works under, or a group lock around it, was marked by
    interrupt_solvers: then a solver's exit is the interruption (an LFD group must not take it
    for a failed steady start and fall back to the time domain) and no new solver starts."""
    lock = getattr(_current, "lock", None)
    while lock is not None:
        # only a lock still held: a released one left in the chain says nothing about this work
        if lock._held and lock.interrupted.is_set():
            return True
        lock = lock._outer
    return False


def register_child(pid: int) -> None:
    """Called by the solver adapters after starting a solver: ties it to the case lock held
    by this thread, if any."""
    lock = getattr(_current, "lock", None)
    if lock is not None:
        lock.add_child(pid)
