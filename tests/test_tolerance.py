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
from dolfinx_cell.scenes.pipette import PipetteParams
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


@pytest.mark.parametrize("scene, params, refine, way, why", [
    ("sphere", SphereParams(degree=2), "auto", "adapted", None),
    ("stretcher", StretcherParams(), "auto", "adapted", None),
    ("compression", CompressionParams(), "auto", "uniform", "refines uniformly"),
    ("pipette", PipetteParams(), "auto", "uniform", "refines uniformly"),
    ("compression", CompressionParams(), "adapted", "adapted", None),  # asked for
    ("block", BlockParams(), "auto", "uniform", "declares no observable"),
    ("block", BlockParams(), "adapted", "uniform", "declares no observable"),
    ("sphere", SphereParams(), "uniform", "uniform", None),
])
def test_how_tol_refines_and_why(scene, params, refine, way, why):
    """auto takes the scene's choice (the plates and the pipette: uniform, measured);
    adapted falls back to uniform where nothing can be adapted, and says why."""
    got, reason = tolerance.choose(load(scene), params, refine)
    assert got == way
    assert reason is None if why is None else why in reason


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


def test_tol_adapts_the_stretcher_for_every_observable():
    """The stretcher at tol = 1e-2: its starting mesh misses the target, the mesh is
    adapted for the pole's strain, and then both observables (the peak strain and the von
    Mises maximum) are estimated on it, the size field scaled until both meet tol/2."""
    from mpi4py import MPI

    met = tolerance.meet(load("stretcher"), StretcherParams(), 1e-2, MPI.COMM_WORLD)
    kinds = [row["kind"] for row in met.meshes]
    assert met.refine == "adapted" and met.size_map is not None
    assert kinds[0] == "start" and met.meshes[0]["worst_relative"] > 5e-3
    assert "adapting" in kinds and kinds[-1] in ("checked", "scaled")
    assert set(met.estimate.errors) == {"peak_strain_axis", "vm_max"}
    assert met.estimate.worst <= 5e-3 and met.meshes[-1]["worst_relative"] == met.estimate.worst
    assert met.params.rtol == 5e-3 and met.result["time_stepping"]["mode"] == "adaptive"


def test_tol_on_the_block_refines_uniformly_and_says_why(capsys):
    import json

    from dolfinx_cell.cli import main

    assert main(["block", "--model", "kv", "--t-off", "30", "--tol", "1e-3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["tol"]
    assert out["refine"] == "uniform" and "declares no observable" in out["why_uniform"]
    assert out["met"] and out["meshes_tried"] == 1


@pytest.mark.parametrize("refine", ["adapted", "uniform"])
def test_a_tol_beyond_the_cell_limit_is_not_met_and_says_so(capsys, monkeypatch, refine):
    """1e-6 on a P2 sphere within 400 cells cannot be met: the run ends normally with the
    finest mesh it could make, ``tol.met`` false, and one warning line naming the limit."""
    import json

    from dolfinx_cell import meshes
    from dolfinx_cell.cli import main

    monkeypatch.setenv(meshes.MAX_CELLS_ENV, "400")
    args = ["sphere", "--degree", "2", "--h", "0.5", "--h-surface", "0.25", "--tol", "1e-6",
            "--tol-mesh", refine, "--json"]
    assert main(args) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert not out["tol"]["met"] and out["error"]["space"]["worst_relative"] > 5e-7
    warnings = [ln for ln in captured.err.splitlines() if "not met" in ln]
    assert len(warnings) == 1 and f"{meshes.MAX_CELLS_ENV}=400" in warnings[0]
