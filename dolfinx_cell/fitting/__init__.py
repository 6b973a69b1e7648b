"""Parameter identification: fit a scene's parameters to measured curves.

* :mod:`.data`: the CSV format and its checks (:func:`read_csv`, :class:`Data`);
* :mod:`.model`: the forward model on one frozen time grid (:class:`ForwardModel`);
* :mod:`.estimate`: the least-squares fit and its uncertainty (:func:`fit`; several
  curves with shared parameters: :func:`fit_curves`; :class:`FitResult`);
* :mod:`.batch`: many curves, distributed over MPI ranks (:func:`fit_batch`).
"""

from __future__ import annotations

from .data import Data, DataError, read_csv
from .estimate import FitResult, fit, fit_curves

__all__ = ["Data", "DataError", "FitResult", "fit", "fit_curves", "read_csv"]
