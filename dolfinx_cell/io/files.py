"""Output: atomic JSON/CSV files and an XDMF writer for ParaView.

The atomic rule
---------------
No run may leave a half-written file under a name where a good file was (or will be).

* :func:`write_json` and :func:`write_csv` write on rank 0 into a temporary file in the
  target folder and move it into place with :func:`os.replace` (atomic on POSIX within
  one file system), so a reader sees either the old file or the complete new one.
* XDMF is written incrementally (a mesh, then one block of fields per output time), so
  that a crashed run keeps everything written so far. dolfinx's ``XDMFFile`` writes to
  the name it is given and puts that ``.h5`` name into the ``.xdmf`` text, so
  :class:`XDMFWriter` writes ``<name>.partial.xdmf`` / ``<name>.partial.h5`` (readable on
  their own while the run goes on or after a crash) and, at a clean close, moves the
  ``.h5`` to ``<name>.h5`` and rewrites the small ``.xdmf`` text with the new ``.h5``
  reference into ``<name>.xdmf`` through a temporary file. The final names therefore
  only ever hold a finished output.
"""

from __future__ import annotations

import csv
import io as _io
import json
import os
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from dolfinx import fem
from mpi4py import MPI

from .. import compat
from ..constitutive.kinematics import von_mises

__all__ = [
    "XDMFWriter", "check_writable", "geometry_degree", "save_figure", "to_json", "write_csv",
    "write_json", "write_text",
]


def check_writable(folder: str | os.PathLike, comm: MPI.Comm = MPI.COMM_WORLD) -> Path:
    """Create ``folder`` if needed and check that files can be created in it.

    Called before any solve, so a bad output folder costs nothing.

    Raises:
        ValueError: ``output folder '<folder>' is not writable (<reason>)``.
    """
    path = Path(folder)
    err = ""
    if comm.rank == 0:
        try:
            path.mkdir(parents=True, exist_ok=True)
            fd, probe = tempfile.mkstemp(prefix=".probe-", dir=path)
            os.close(fd)
            os.unlink(probe)
        except OSError as exc:
            err = exc.strerror or type(exc).__name__
    err = comm.bcast(err, root=0)
    if err:
        raise ValueError(f"output folder '{folder}' is not writable ({err})")
    return path


def write_text(path: str | os.PathLike, text: str, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Write ``text`` to ``path`` atomically (rank 0 writes; every rank waits)."""
    if comm.rank == 0:
        target = Path(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o644)
            os.replace(tmp, target)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    comm.barrier()


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def to_json(obj: Any, indent: int | None = None) -> str:
    """``obj`` as standard JSON text (sorted keys; numpy values allowed).

    Raises:
        ValueError: ``obj`` holds a NaN or an infinity.
    """
    try:
        return json.dumps(obj, indent=indent, sort_keys=True, default=_jsonable,
                          allow_nan=False)
    except ValueError:
        raise ValueError("a result is not finite (NaN or infinity), which standard JSON "
                         "cannot hold") from None


def write_json(path: str | os.PathLike, obj: Any, comm: MPI.Comm = MPI.COMM_WORLD) -> None:
    """Write ``obj`` as indented, standard JSON to ``path`` atomically (numpy scalars and
    arrays allowed; NaN and infinities are refused, since standard JSON has none).

    The object is serialised completely before the file is touched, so an object that
    cannot be serialised leaves no file behind.
    """
    text = to_json(obj, indent=2) + "\n"
    write_text(path, text, comm)


def write_csv(
    path: str | os.PathLike,
    header: Sequence[str],
    rows: Iterable[Sequence[Any]],
    comm: MPI.Comm = MPI.COMM_WORLD,
) -> None:
    """Write a CSV table with a header line to ``path`` atomically."""
    buf = _io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(list(header))
    for row in rows:
        row = list(row)
        if len(row) != len(header):
            raise ValueError(f"CSV row has {len(row)} entries, header has {len(header)}")
        w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    write_text(path, buf.getvalue(), comm)


def save_figure(fig: Any, path: str | os.PathLike, tight: bool = True, dpi: int = 120) -> None:
    """Save a matplotlib figure atomically (temporary name, then rename) and close it.

    Call it on the rank that plots (rank 0); ``tight`` applies ``tight_layout`` first.
    """
    import matplotlib.pyplot as plt

    path = Path(path)
    if tight:
        fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if tmp.exists():
            tmp.unlink()


def geometry_degree(mesh: Any) -> int:
    """Polynomial degree of the mesh's coordinate element (2 for curved quadratic cells)."""
    return int(mesh.geometry.cmap.degree)


class XDMFWriter:
    """Write a mesh once and fields at chosen times into one XDMF/HDF5 pair.

    Every field is interpolated into a Lagrange space of the mesh's geometric degree
    (scalar or 2-vector), the only kind dolfinx's XDMF writer accepts on both 0.5 and
    0.9. Use as a context manager::

        with XDMFWriter(folder / "sphere.xdmf", mesh) as xw:
            xw.write(t, u, stress=sim.stress(), extra={"E": expr})

    Args:
        path: final ``.xdmf`` file name (the ``.h5`` sits next to it).
        mesh: the dolfinx mesh.
    """

    def __init__(self, path: str | os.PathLike, mesh: Any):
        from dolfinx.io import XDMFFile

        self.path = Path(path)
        if self.path.suffix != ".xdmf":
            raise ValueError(f"XDMF file name must end in .xdmf, got path='{path}'")
        self.mesh = mesh
        self.comm = mesh.comm
        stem = self.path.with_suffix("")
        self.partial = Path(f"{stem}.partial.xdmf")
        self.degree = geometry_degree(mesh)
        self._V = compat.create_vector_space(mesh, "Lagrange", self.degree)
        self._S = compat.create_scalar_space(mesh, "Lagrange", self.degree)
        self._ipts = compat.interpolation_points(self._S)
        self._out: dict[str, Any] = {}
        self._expr: dict[str, Any] = {}
        self._file = XDMFFile(self.comm, str(self.partial), "w")
        self._file.write_mesh(mesh)
        self.closed = False

    def _field(self, name: str, vector: bool) -> Any:
        if name not in self._out:
            self._out[name] = fem.Function(self._V if vector else self._S, name=name)
        return self._out[name]

    def _interpolate(self, name: str, value: Any, vector: bool) -> Any:
        f = self._field(name, vector)
        if isinstance(value, fem.Function):
            f.interpolate(value)
        else:  # a UFL expression: compiled once per name, evaluated at the nodes
            if name not in self._expr:
                self._expr[name] = compat.compile_expression(value, self._ipts)
            f.interpolate(self._expr[name])
        f.x.scatter_forward()
        return f

    def write(
        self,
        t: float,
        displacement: Any,
        stress: Any | None = None,
        extra: dict[str, Any] | None = None,
    ) -> None:
        """Write the fields of time ``t`` and flush them to disk.

        Args:
            t: time stamp.
            displacement: the displacement Function (any degree).
            stress: UFL 3x3 stress tensor; its von Mises value is written as ``von_mises``.
            extra: further scalar fields, name -> Function or UFL expression
                (e.g. material parameter fields).
        """
        if self.closed:
            raise ValueError(f"XDMF file '{self.path}' is already closed")
        fields = [self._interpolate("displacement", displacement, True)]
        if stress is not None:
            fields.append(self._interpolate("von_mises", von_mises(stress), False))
        for name, value in (extra or {}).items():
            if name == "displacement" or (name == "von_mises" and stress is not None):
                raise ValueError(f"extra field name {name!r} is reserved")
            fields.append(self._interpolate(name, value, False))
        for f in fields:
            self._file.write_function(f, float(t))
        # dolfinx saves the XML after every write; the HDF5 data follow with the flush.
        flush = getattr(self._file, "flush", None)
        if flush is not None:
            flush()

    def close(self) -> None:
        """Close the file and move the finished pair to its final names."""
        if self.closed:
            return
        self._file.close()
        self.closed = True
        if self.comm.rank == 0:
            old_h5 = self.partial.with_suffix(".h5")
            new_h5 = self.path.with_suffix(".h5")
            text = self.partial.read_text(encoding="utf-8").replace(old_h5.name, new_h5.name)
            os.replace(old_h5, new_h5)
        else:
            text = ""
        write_text(self.path, text, self.comm)
        if self.comm.rank == 0:
            self.partial.unlink()
        self.comm.barrier()

    def abandon(self) -> None:
        """Close without renaming: the ``.partial`` pair keeps what was written."""
        if not self.closed:
            self._file.close()
            self.closed = True

    def __enter__(self) -> XDMFWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abandon()
