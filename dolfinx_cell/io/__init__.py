"""Input and output: atomic files and figures (:mod:`.files`), the XDMF/HDF5 pair
(:mod:`.xdmf`), the file set of a run (:mod:`.runfiles`), what a person reads
(:mod:`.report`) and interrupts (:mod:`.interrupts`)."""

from __future__ import annotations

from . import files as _files
from . import xdmf as _xdmf
from .files import *  # noqa: F401,F403  (the package's public file helpers)
from .xdmf import *  # noqa: F401,F403

__all__ = [*_files.__all__, *_xdmf.__all__]
