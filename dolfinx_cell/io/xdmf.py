"""The XDMF/HDF5 pair of a run, written as it goes and for ParaView.

XDMF is written incrementally (a mesh, then one block of fields per output time), so that
a crashed run keeps everything written so far. dolfinx's ``XDMFFile`` writes to the name
it is given and puts that ``.h5`` name into the ``.xdmf`` text, so :class:`XDMFWriter`
writes ``<name>.partial.xdmf`` / ``<name>.partial.h5`` (readable on their own while the
run goes on or after a crash) and, at a clean close, moves the ``.h5`` to ``<name>.h5``
and rewrites the small ``.xdmf`` text with the new ``.h5`` reference into
``<name>.xdmf`` through a temporary file (:meth:`XDMFWriter.finish` does the same into
another folder: the staging folder of :mod:`.runfiles`). The final names therefore only
ever hold a finished output.

The ``.h5`` is flushed after every field, so the partial pair is readable at any moment.
HDF5 failures (a full disk) are raised as :class:`~.files.OutputError` naming the file,
without HDF5's own ``HDF5-DIAG`` lines, and the file is then closed without writing more
(:mod:`.hdf5`): it keeps what the last good flush wrote.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from dolfinx import fem

from .. import compat
from ..constitutive.kinematics import von_mises
from . import hdf5
from .files import OutputError, output_error, write_atomic

__all__ = ["XDMFWriter", "geometry_degree"]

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
        self.closed = True  # until the file exists
        self.failed = False  # an HDF5 write failed: the file takes no more
        hdf5.quiet()
        try:
            self._file = XDMFFile(self.comm, str(self.partial), "w")
        except RuntimeError as exc:
            raise output_error(self.partial.with_suffix(".h5"), exc) from exc
        self.closed = False
        try:
            with self._io():
                self._file.write_mesh(mesh)
                self._flush()
        except OutputError:
            self.abandon()
            raise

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
        if self.closed or self.failed:
            why = "an earlier write failed" if self.failed else "it is already closed"
            raise ValueError(f"XDMF file '{self.path}' takes no more fields: {why}")
        fields = [self._interpolate("displacement", displacement, True)]
        if stress is not None:
            fields.append(self._interpolate("von_mises", von_mises(stress), False))
        for name, value in (extra or {}).items():
            if name == "displacement" or (name == "von_mises" and stress is not None):
                raise ValueError(f"extra field name {name!r} is reserved")
            fields.append(self._interpolate(name, value, False))
        with self._io():
            for f in fields:  # dolfinx saves the XML after each; the HDF5 data follow
                self._file.write_function(f, float(t))
                self._flush()

    def _flush(self) -> None:
        if not hdf5.flush(self.partial.with_suffix(".h5")):
            raise RuntimeError("Failed to flush the HDF5 file")

    @contextlib.contextmanager
    def _io(self) -> Iterator[None]:
        """dolfinx's HDF5 failures (``RuntimeError: Failed to ... HDF5 ...``) as
        :class:`OutputError` naming the file and, where it can be told, the reason."""
        try:
            yield
        except RuntimeError as exc:
            if "HDF5" not in str(exc):
                raise
            self.failed = True
            raise output_error(self.partial.with_suffix(".h5"), exc) from exc

    def _close_file(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.failed:  # what is on disk is what the last good flush wrote: keep it so
            hdf5.discard_writes(self.partial.with_suffix(".h5"))
        try:
            with self._io():
                self._file.close()
        except OutputError:
            # dolfinx keeps the HDF5 handle after a failed close, and its destructor would
            # close it again, which crashes HDF5: the object is kept alive for good
            ctypes.pythonapi.Py_IncRef(ctypes.py_object(self._file))
            raise

    def finish(self, folder: str | os.PathLike | None = None) -> tuple[Path, Path]:
        """Close the file and write the finished pair under the final names into
        ``folder`` (default: beside the partial pair); the partial ``.xdmf`` text stays.

        The ``.xdmf`` text is written first and the ``.h5`` moved last, so that a failure
        leaves the partial pair whole.

        Returns:
            The final ``.xdmf`` and ``.h5`` paths.

        Raises:
            OutputError: the file could not be closed or written.
        """
        if self.failed:
            raise OutputError(f"cannot write '{self.partial.with_suffix('.h5')}': an "
                              "earlier write failed")
        self._close_file()
        folder = self.path.parent if folder is None else Path(folder)
        xdmf, h5 = folder / self.path.name, folder / self.path.with_suffix(".h5").name
        old_h5 = self.partial.with_suffix(".h5")
        err: OutputError | None = None
        if self.comm.rank == 0:
            try:
                text = self.partial.read_text(encoding="utf-8").replace(old_h5.name, h5.name)
                write_atomic(xdmf, text)
                os.replace(old_h5, h5)
            except OSError as exc:
                err = OutputError(f"cannot write '{xdmf}': {exc.strerror or exc}")
        err = self.comm.bcast(err, root=0) if self.comm.size > 1 else err
        if err is not None:
            raise err
        return xdmf, h5

    def close(self) -> None:
        """Close the file and move the finished pair to its final names."""
        if self.closed:
            return
        self.finish()
        if self.comm.rank == 0:
            self.partial.unlink()
        self.comm.barrier()

    def abandon(self) -> None:
        """Close without renaming: the ``.partial`` pair keeps what was written.

        Never raises: it is called while another failure is on its way; a file that
        cannot be closed (a full disk) is left as HDF5 left it.
        """
        try:
            self._close_file()
        except OutputError:
            pass

    def __enter__(self) -> XDMFWriter:
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abandon()
