"""The command line: bad input is one line on stderr, exit 2, nothing solved or written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "dolfinx_cell", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


BAD = [
    (["--nu", "0.5"], "nu=0.5"),
    (["--nu", "0.7"], "nu=0.7"),
    (["--nu", "-1"], "nu=-1"),
    (["--nu", "-1.5"], "nu=-1.5"),
    (["--G", "0"], "G=0"),
    (["--G", "-3"], "G=-3"),
    (["--n", "3"], "n=3"),
    (["--n", "-2"], "n=-2"),
    (["--h", "0"], "h=0"),
    (["--h", "-0.1"], "h=-0.1"),
    (["--h", "1.5"], "h=1.5"),
    (["--h", "0.2", "--h-surface", "0.3"], "h_surface=0.3"),
    (["--degree", "0"], "degree=0"),
    (["--n", "2.5"], "--n"),
    (["--formulation", "bogus"], "bogus"),
    (["--formulation", "mixed", "--degree", "1"], "degree >= 2"),
]


@pytest.mark.parametrize("args,fragment", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input(tmp_path: Path, args: list[str], fragment: str):
    r = cli("sphere", *args, "--json", cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("dolfinx_cell: error: ")
    assert fragment in lines[0]
    assert "Traceback" not in r.stderr
    assert r.stdout == ""
    assert list(tmp_path.iterdir()) == []


def test_bad_input_with_out_writes_nothing(tmp_path: Path):
    r = cli("sphere", "--nu", "0.5", "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert r.returncode == 2 and "nu=0.5" in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_unwritable_out(tmp_path: Path):
    blocker = tmp_path / "afile"  # a file where a folder is needed: unwritable even for root
    blocker.write_text("x")
    r = cli("sphere", "--out", str(blocker / "out"), cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "output folder" in lines[0] and "not writable" in lines[0]
    assert str(blocker / "out") in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_unknown_scene_and_help(tmp_path: Path):
    r = cli("nosuch", cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr
    h = cli("--help", cwd=tmp_path)
    assert h.returncode == 0 and "sphere" in h.stdout
    hs = cli("sphere", "--help", cwd=tmp_path)
    assert hs.returncode == 0 and "--nu" in hs.stdout and "--json" in hs.stdout


def test_good_run_json(tmp_path: Path):
    r = cli("sphere", "--n", "4", "--nu", "0.49", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)  # exactly one JSON object on stdout
    for key in ("strain_axis", "strain_equator", "analytic_axis", "analytic_equator",
                "rel_error_axis", "rel_error_equator", "dofs", "solve_seconds",
                "dolfinx_version"):
        assert key in out
    assert out["n"] == 4 and out["nu"] == 0.49
    # the default discretization's accuracy claim (docs/validation.md): < 1e-4
    assert out["rel_error_axis"] < 1e-4 and out["rel_error_equator"] < 1e-4
    rel = abs(out["strain_axis"] - out["analytic_axis"]) / abs(out["analytic_axis"])
    assert abs(rel - out["rel_error_axis"]) <= 1e-12
    assert list(tmp_path.iterdir()) == []  # no --out: nothing written


def test_good_run_with_out(tmp_path: Path):
    out = tmp_path / "res"
    r = cli("sphere", "--n", "2", "--h", "0.5", "--degree", "2", "--G", "3", "--out", str(out),
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        "sphere.csv", "sphere.h5", "sphere.json", "sphere.xdmf"]
    summary = json.loads((out / "sphere.json").read_text())
    assert summary["G"] == 3.0 and summary["degree"] == 2
    assert summary["E"] == pytest.approx(2 * 3.0 * (1 + summary["nu"]), rel=1e-15)


def test_progress_goes_to_stderr(tmp_path: Path):
    """--progress reports steps on stderr; stdout still holds exactly one JSON object."""
    r = cli("block", "--model", "sls", "--dt", "1", "--t-end", "20", "--progress", "--json",
            "--series", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    steps = [ln for ln in r.stderr.splitlines() if ln.startswith("[block] step ")]
    assert steps and steps[-1].startswith("[block] step 21/21 ")  # 20 steps + the jump step
    out = json.loads(r.stdout)
    assert len(out["t"]) == 22 and out["counters"]["solves"] == 21  # one line per state
