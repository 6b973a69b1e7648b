"""dolfinx_cell: axisymmetric viscoelastic finite-element models of single-cell mechanics.

The package is import-light: importing it loads no dolfinx. Use the modules directly:
``dolfinx_cell.discrete.problem.Simulation``, ``dolfinx_cell.constitutive.materials``,
``dolfinx_cell.scenes.*``,
or the command line ``python -m dolfinx_cell``.
"""

__version__ = "0.1.0"
#: Environment variable that turns on progress reports (rank 0, stderr) of every run.
PROGRESS_ENV = "DOLFINX_CELL_PROGRESS"
__all__ = ["PROGRESS_ENV", "__version__"]
