"""The JIT compiler's side effects, tamed: its log lines, its cache locks, its cache folder.

FFCx compiles every form and expression into a C module in dolfinx's JIT cache folder
(``$XDG_CACHE_HOME/fenics``, default ``~/.cache/fenics``). Two things about that cache
reach a user, and this module handles both (the compiler's log lines are quieted by
:mod:`dolfinx_cell.logs`):

* **Stale locks.** FFCx's ``get_cached_module`` creates ``<module>.c`` exclusively as a
  lock and waits (10 s) for ``<module>.c.cached``. Its clean-up (``.c`` renamed to
  ``.c.failed``) catches ``Exception`` only, so an interrupt (SIGINT, SIGTERM raised as an
  exception, SIGKILL) during a compile leaves a lock nobody releases, and every later run
  fails with ``TimeoutError`` (FFCx 0.5 and 0.9 alike). :func:`install` wraps that one
  function: each lock this package takes gets an owner record (``<module>.c.owner``:
  host, pid namespace, pid, process start time), and a lock whose owner is gone (or this
  very process, which abandoned it), or that has no owner known and is older than FFCx's
  own timeout (when FFCx itself gives up: a plain dolfinx script's lock), is removed and
  compiled again, with one warning line. A live owner's lock is never removed; its
  compile is waited for (longer than FFCx's 10 s: up to :data:`LIVE_WAIT_S`). The check
  and the taking of a lock are serialised by a ``flock`` on the cache folder, so two runs
  that find the same stale lock do not both compile it.
* **An unwritable cache folder** (read-only HOME, bad ``XDG_CACHE_HOME``): the kinder
  choice is to run anyway. :func:`plan_cache` picks a private folder under the system's
  temporary folder (``dolfinx_cell-jit-<uid>``, kept between runs until the temporary
  folder is cleaned) and the first compile warns once, in one line, naming both folders
  and ``XDG_CACHE_HOME``. If no folder can be written the compile raises
  :class:`CacheError` (a ValueError: the CLI's one line, exit 2, before any solve).

Only the standard library is imported here; FFCx is imported by :func:`install`, which
:mod:`dolfinx_cell.compat` calls (with the release-specific cache default) on import.
"""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import shutil
import socket
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "LIVE_WAIT_S",
    "CacheError",
    "CachePlan",
    "CacheWarning",
    "install",
    "plan_cache",
    "stale_reason",
    "write_owner",
]

#: How long a compile by a live process of this machine is waited for (seconds).
LIVE_WAIT_S = 900.0
_OWNER_SUFFIX = ".c.owner"


# ------------------------------------------------------------------ the cache folder


class CacheError(ValueError):
    """The JIT cache folder cannot be created or written (one line, before any solve)."""


class CacheWarning(UserWarning):
    """The JIT cache went to a temporary folder because the usual one cannot be written."""


@dataclass(frozen=True)
class CachePlan:
    """Where compiled kernels go.

    Attributes:
        folder: the folder to use, or None if none can be written.
        wanted: the usual folder (dolfinx's default).
        reason: why ``wanted`` cannot be used ("" if it can).
    """

    folder: Path | None
    wanted: Path
    reason: str = ""

    def message(self) -> str:
        """The one line a user reads (the warning, or the error if no folder works)."""
        head = f"the JIT cache folder {self.wanted} cannot be written ({self.reason})"
        hint = "set XDG_CACHE_HOME to a writable folder"
        if self.folder is None:
            return f"{head}, nor a temporary one; {hint}"
        return f"{head}; compiling into {self.folder} instead ({hint} to keep the kernels)"


def _unwritable(folder: Path) -> str:
    """Why ``folder`` cannot hold the cache ("" if it can), creating it if missing."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{type(exc).__name__}: {exc.strerror or exc}"
    if not os.access(folder, os.W_OK | os.X_OK):
        return "PermissionError: not writable"
    return ""


def _private(folder: Path) -> bool:
    """``folder`` is a real folder of this user that no one else may write."""
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        st = folder.lstat()
    except OSError:
        return False
    uid = os.getuid() if hasattr(os, "getuid") else st.st_uid
    return folder.is_dir() and not folder.is_symlink() and st.st_uid == uid \
        and not st.st_mode & 0o022


def plan_cache(wanted: Path, tmp_root: Path | None = None) -> CachePlan:
    """The cache folder to use when dolfinx's default is ``wanted``.

    Args:
        wanted: dolfinx's default cache folder (created here if missing).
        tmp_root: where a fallback goes (default: the system's temporary folder).

    Returns:
        ``wanted`` if it can be written; else ``<tmp_root>/dolfinx_cell-jit-<uid>`` (private
        to this user, shared by its runs and ranks), or a fresh private temporary folder
        removed at exit if that one is not safe; ``folder`` None if nothing can be written.
    """
    wanted = Path(wanted).expanduser()
    reason = _unwritable(wanted)
    if not reason:
        return CachePlan(wanted, wanted)
    root = Path(tmp_root) if tmp_root is not None else Path(tempfile.gettempdir())
    uid = os.getuid() if hasattr(os, "getuid") else 0
    shared = root / f"dolfinx_cell-jit-{uid}"
    if _private(shared) and not _unwritable(shared):
        return CachePlan(shared, wanted, reason)
    try:
        fresh = Path(tempfile.mkdtemp(prefix="dolfinx_cell-jit-", dir=root))
    except OSError:
        return CachePlan(None, wanted, reason)
    atexit.register(shutil.rmtree, fresh, True)
    return CachePlan(fresh, wanted, reason)


# ------------------------------------------------------------------- stale locks


def _start_time(pid: int) -> str:
    """The kernel's start time of process ``pid`` ("" if unknown), to tell reused pids."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return ""
    return stat.rpartition(")")[2].split()[19]


def _pid_namespace() -> str:
    try:
        return os.readlink("/proc/self/ns/pid")
    except OSError:
        return ""


def _record(pid: int | None = None) -> dict[str, Any]:
    pid = os.getpid() if pid is None else int(pid)
    return {"host": socket.gethostname(), "pidns": _pid_namespace(), "pid": pid,
            "start": _start_time(pid)}


def _owner_file(c_file: Path) -> Path:
    return c_file.with_name(c_file.name[: -len(".c")] + _OWNER_SUFFIX)


def write_owner(c_file: Path, pid: int | None = None) -> None:
    """Record the owner of the lock ``c_file``: process ``pid`` of this machine.

    Written atomically next to the lock (``<module>.c.owner``); a record that cannot be
    written leaves the lock of unknown owner, recovered after the timeout.

    Args:
        c_file: the ``<module>.c`` lock.
        pid: the owner (default: this process).
    """
    rec = _owner_file(c_file)
    tmp = rec.with_name(f"{rec.name}.{os.getpid()}")
    try:
        tmp.write_text(json.dumps(_record(pid)))
        os.replace(tmp, rec)
    except OSError:
        _remove(tmp)


def _read_owner(c_file: Path) -> dict[str, Any] | None:
    try:
        rec = json.loads(_owner_file(c_file).read_text())
        return rec if isinstance(rec, dict) and isinstance(rec.get("pid"), int) else None
    except (OSError, ValueError):
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def _owner_state(c_file: Path) -> str:
    """The owner of the lock: live, gone, or unknown (no record, or not of this machine)."""
    rec = _read_owner(c_file)
    me = _record()
    if rec is None or rec.get("host") != me["host"] or rec.get("pidns") != me["pidns"]:
        return "unknown"
    pid = rec["pid"]
    if pid == me["pid"]:  # compiles are synchronous: this process abandoned it
        return "gone"
    if not _alive(pid) or (rec.get("start") and rec.get("start") != _start_time(pid)):
        return "gone"
    return "live"


def stale_reason(c_file: Path, timeout: float, now: float | None = None) -> str:
    """Why the lock ``c_file`` (a ``.c`` without ``.c.cached``) is stale ("" if it is not).

    Args:
        c_file: the ``<module>.c`` file.
        timeout: FFCx's wait (seconds): an ownerless lock older than it is stale.
        now: the current time (default: :func:`time.time`).

    Returns:
        "" for a finished module, a live owner's lock or a young lock of unknown owner;
        otherwise the reason, for the log.
    """
    if c_file.with_suffix(".c.cached").exists():
        return ""
    try:
        age = (time.time() if now is None else now) - c_file.stat().st_mtime
    except FileNotFoundError:
        return ""
    state = _owner_state(c_file)
    if state == "gone":
        return "its compiling process is gone"
    if state == "unknown" and age > timeout:
        return f"no live owner known and {age:.0f} s old"
    return ""


@contextlib.contextmanager
def _serialised(folder: Path) -> Iterator[None]:
    """An exclusive ``flock`` on the cache folder (nothing where flock is unavailable)."""
    try:
        import fcntl

        fd = os.open(folder / ".dolfinx_cell.lock", os.O_RDWR | os.O_CREAT, 0o600)
    except (ImportError, OSError):
        yield
        return
    try:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _remove(path: Path) -> None:
    with contextlib.suppress(OSError):
        path.unlink()


_OWNED: set[Path] = set()
_STATE: dict[str, Any] = {"original": None, "plan": None, "warned": False}


def _tidy() -> None:
    """Drop the owner records of this process's locks whose module is finished."""
    for c in list(_OWNED):
        if c.with_suffix(".c.cached").exists() or not c.exists():
            _remove(_owner_file(c))
            _OWNED.discard(c)


def _rank() -> int:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank


def _announce(folder: Path) -> None:
    """Warn once per process (rank 0) when ``folder`` is the fallback of the plan."""
    plan: CachePlan | None = _STATE["plan"]
    if plan is not None and plan.folder == folder and plan.reason and not _STATE["warned"]:
        _STATE["warned"] = True
        if _rank() == 0:
            warnings.warn(plan.message(), CacheWarning, stacklevel=3)


def _usable(folder: Path) -> None:
    """Raise :class:`CacheError` (one line) if ``folder`` cannot take a new module."""
    reason = _unwritable(folder)
    if reason:
        raise CacheError(CachePlan(None, folder, reason).message())


def _take(original: Callable[..., Any], module_name: str, object_names: Any,
          folder: Path, timeout: int) -> Any:
    out = original(module_name, object_names, folder, timeout)
    if out[0] is None:  # the lock is ours: compile follows
        write_owner(folder / f"{module_name}.c")
        _OWNED.add(folder / f"{module_name}.c")
    return out


def _get_cached_module(module_name: str, object_names: Any, cache_dir: Any,
                       timeout: int) -> Any:
    """FFCx's ``get_cached_module`` with owner records and stale-lock recovery."""
    original = _STATE["original"]
    folder = Path(cache_dir)
    c_file = folder / f"{module_name}.c"
    _announce(folder)
    if c_file.with_suffix(".c.cached").exists():  # warm: load
        return original(module_name, object_names, folder, timeout)
    _usable(folder)
    _tidy()
    t0 = time.monotonic()
    while True:
        with _serialised(folder):
            reason = stale_reason(c_file, timeout)
            if reason:
                warnings.warn(f"removed the stale JIT lock {c_file} ({reason}); compiling it "
                              "again", CacheWarning, stacklevel=2)
                _remove(c_file)
                _remove(_owner_file(c_file))
            if not c_file.exists():
                return _take(original, module_name, object_names, folder, timeout)
        try:  # a lock in use (or just finished): FFCx waits for it
            return _take(original, module_name, object_names, folder, timeout)
        except TimeoutError:  # still locked: wait on, unless waited too long
            if time.monotonic() - t0 > LIVE_WAIT_S:
                raise


def install(plan: CachePlan | None = None) -> None:
    """Wrap FFCx's ``get_cached_module`` (once) and remember the cache ``plan``.

    Args:
        plan: the cache folder decision of :func:`plan_cache`; a fallback is announced by
            one warning at the first compile, a missing folder raises :class:`CacheError`.
    """
    import ffcx.codegeneration.jit as ffcx_jit

    if plan is not None:
        _STATE["plan"] = plan
    if _STATE["original"] is None:
        _STATE["original"] = ffcx_jit.get_cached_module
        ffcx_jit.get_cached_module = _get_cached_module
        atexit.register(_tidy)
