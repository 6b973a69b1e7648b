"""``--tol``'s choice of mesh (:mod:`dolfinx_cell.tolerance`): adapted where the scene
admits it, uniform otherwise, and why; bad input refused before any run.

The runs themselves (a sphere meeting 1e-4 both ways) are in ``tests/test_space_error.py``;
the stretcher, the pipette and the plates in ``benchmarks/bench_accuracy.py``.
"""

from __future__ import annotations

import pytest

from dolfinx_cell import tolerance
from dolfinx_cell.scenes.block import BlockParams
from dolfinx_cell.scenes.compression import CompressionParams
from dolfinx_cell.scenes.contract import load
from dolfinx_cell.scenes.sphere import SphereParams
from dolfinx_cell.scenes.stretcher import StretcherParams


@pytest.mark.parametrize("scene, params", [
    ("sphere", SphereParams(degree=2)),  # degree p + 1 on the same mesh
    ("stretcher", StretcherParams()),
    ("compression", CompressionParams(degree=1)),  # contact: P2 beside P1 on one mesh
    ("compression", CompressionParams(degree=2)),  # and P1 beside P2 (no P3 with contact)
])
def test_adaptable_scenes(scene, params):
    assert tolerance.adaptable(load(scene), params) is None


def test_not_adaptable_says_why():
    """The block is exact in space: it declares nothing to adapt for."""
    assert "declares no observable" in tolerance.adaptable(load("block"), BlockParams())


class _NoRuns:
    """A scene that fails the test if anything is run."""

    name = "none"

    def run(self, *args, **kwargs):
        raise AssertionError("a run started before the input was checked")

    simulate = run

    def adapt_observable(self, params):
        return ("x", "end", None)


@pytest.mark.parametrize("kwargs, field", [
    ({"tol": 0.0}, "tol=0.0"), ({"tol": float("nan")}, "tol=nan"), ({"tol": 0.9}, "tol=0.9"),
    ({"tol": 1e-3, "refine": "finest"}, "refine='finest'"),
])
def test_bad_input_is_refused_before_any_run(kwargs, field):
    with pytest.raises(ValueError, match=field.replace("(", r"\(")):
        tolerance.meet(_NoRuns(), SphereParams(), **kwargs)


def test_cli_refuses_a_bad_tol_mesh_in_one_line(capsys):
    from dolfinx_cell.cli import main

    assert main(["sphere", "--tol", "1e-3", "--tol-mesh", "finest"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tol-mesh" in err[0] and "finest" in err[0]
