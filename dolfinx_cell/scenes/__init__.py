"""Ready-made scenes: each module builds a :class:`~dolfinx_cell.scene.Scene` and observables."""
