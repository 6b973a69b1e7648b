"""Input and output: atomic files, XDMF, figures (:mod:`.files`), the file set of a run
(:mod:`.runfiles`), what a person reads (:mod:`.report`) and interrupts
(:mod:`.interrupts`)."""

from __future__ import annotations

from .files import *  # noqa: F401,F403  (the package's public file helpers)
from .files import __all__  # noqa: F401
