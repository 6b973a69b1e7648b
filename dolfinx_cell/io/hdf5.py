"""The few HDF5 C calls dolfinx does not expose, made through :mod:`ctypes`.

dolfinx's ``XDMFFile`` neither flushes its HDF5 file nor survives a failed close: HDF5
keeps a file whose ``H5Fclose`` failed (a full disk) half closed and crashes when MPI is
finalized. :class:`~.xdmf.XDMFWriter` therefore

* turns off HDF5's automatic error printing (:func:`quiet`; the ``HDF5-DIAG`` lines),
  since dolfinx raises each failure as an exception anyway;
* flushes the file after each field (:func:`flush`), so that the partial ``.h5`` is
  readable at any moment (while the run holds it open, by a reader that does not lock:
  ``HDF5_USE_FILE_LOCKING=FALSE``, h5py's ``locking=False``) and a full disk shows up in
  a flush, which HDF5 recovers from;
* after such a failure, points HDF5's descriptors of the file at ``/dev/null``
  (:func:`discard_writes`), so that the close succeeds: the file on disk keeps what the
  last good flush wrote.

The library is the one already loaded into the process (found in ``/proc/self/maps``), so
no second copy is opened. Every function is a no-op where this cannot be done (no
``/proc``, no such symbol), which leaves dolfinx's own behaviour.
"""

from __future__ import annotations

import ctypes
import os
from pathlib import Path

__all__ = ["discard_writes", "flush", "quiet"]

H5E_DEFAULT = 0  # the default error stack (hid_t 0 since HDF5 1.10)
H5F_OBJ_FILE = 0x0001
H5F_OBJ_ALL = 0x001F
H5F_SCOPE_GLOBAL = 1
_LIBS: dict[str, ctypes.CDLL] = {}  # path -> the loaded library, with its prototypes set


def _libraries() -> list[ctypes.CDLL]:
    """The HDF5 C libraries loaded into this process (parallel and serial builds)."""
    try:
        with open("/proc/self/maps", encoding="utf-8") as f:
            paths = {line.split()[-1] for line in f if "/libhdf5" in line}
    except OSError:
        return []
    for path in sorted(paths - set(_LIBS)):
        name = os.path.basename(path)
        if not name.startswith("libhdf5") or any(k in name for k in ("_hl", "cpp", "fortran")):
            continue
        try:
            lib = ctypes.CDLL(path)
            _prototypes(lib)
        except (OSError, AttributeError):
            continue
        if os.environ.get("DOLFINX_CELL_DEBUG") != "1":
            lib.H5Eset_auto2(H5E_DEFAULT, None, None)
        _LIBS[path] = lib
    return list(_LIBS.values())


def _prototypes(lib: ctypes.CDLL) -> None:
    i64, size = ctypes.c_int64, ctypes.c_size_t
    for name, args, res in (
            ("H5Eset_auto2", [i64, ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int),
            ("H5Fget_obj_count", [i64, ctypes.c_uint], ctypes.c_ssize_t),
            ("H5Fget_obj_ids", [i64, ctypes.c_uint, size, ctypes.POINTER(i64)],
             ctypes.c_ssize_t),
            ("H5Fget_name", [i64, ctypes.c_char_p, size], ctypes.c_ssize_t),
            ("H5Fflush", [i64, ctypes.c_int], ctypes.c_int)):
        fn = getattr(lib, name)
        fn.argtypes, fn.restype = args, res


def quiet() -> None:
    """Turn off the automatic error printing of every loaded HDF5 library, unless
    ``DOLFINX_CELL_DEBUG=1`` (done once per library, when it is first seen)."""
    _libraries()


def _file_ids(lib: ctypes.CDLL, path: Path) -> list[int]:
    """The open HDF5 file ids of ``lib`` whose name is ``path``."""
    count_of, ids_of, name_of = lib.H5Fget_obj_count, lib.H5Fget_obj_ids, lib.H5Fget_name
    n = count_of(H5F_OBJ_ALL, H5F_OBJ_FILE)
    if n <= 0:
        return []
    ids = (ctypes.c_int64 * n)()
    n = ids_of(H5F_OBJ_ALL, H5F_OBJ_FILE, n, ids)
    target = os.path.abspath(path)
    found = []
    for fid in ids[:max(n, 0)]:
        buf = ctypes.create_string_buffer(4096)
        if name_of(fid, buf, len(buf)) > 0 and \
                os.path.abspath(os.fsdecode(buf.value)) == target:
            found.append(int(fid))
    return found


def flush(path: Path) -> bool:
    """Flush the open HDF5 file ``path`` to disk (collective in parallel).

    Returns:
        False if HDF5 reported a failure (a full disk); True otherwise, also when the
        file could not be found (nothing was done).
    """
    ok = True
    for lib in _LIBS.values() or _libraries():
        for fid in _file_ids(lib, path):
            ok = lib.H5Fflush(fid, H5F_SCOPE_GLOBAL) >= 0 and ok
    return ok


def discard_writes(path: Path) -> None:
    """Point this process's descriptors of the file ``path`` at ``/dev/null``: later
    writes (a close's flush) succeed and change nothing on disk."""
    target = os.path.realpath(path)
    try:
        fds = os.listdir("/proc/self/fd")
    except OSError:
        return
    # an anonymous in-memory file, not /dev/null: the close also sets the file's size
    null = os.memfd_create("dolfinx_cell-discarded") if hasattr(os, "memfd_create") \
        else os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            try:
                if os.readlink(f"/proc/self/fd/{fd}") == target:
                    os.dup2(null, int(fd))
            except OSError:
                continue
    finally:
        os.close(null)
