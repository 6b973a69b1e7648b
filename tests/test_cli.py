"""The command line: bad input is one line on stderr, exit 2, nothing solved or written.

The cases run ``dolfinx_cell.cli.main`` in this process (the ``cli_main`` fixture of
conftest.py: output captured at the file descriptors, the process state restored); one
test runs ``python -m dolfinx_cell`` itself, for the exit status and the real streams.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """``python -m dolfinx_cell`` in a fresh process (about a second of imports)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run([sys.executable, "-m", "dolfinx_cell", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)


def _one_error_line(status: int, out: str, err: str, fragment: str) -> None:
    """The promise for bad input: exit 2, one stderr line naming it, nothing on stdout."""
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("dolfinx_cell: error: ")
    assert fragment in lines[0]
    assert "Traceback" not in err
    assert out == ""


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
def test_bad_input(cli_main, tmp_path: Path, args: list[str], fragment: str):
    """In this process (the current folder is tmp_path): nothing is written there either."""
    _one_error_line(*cli_main(["sphere", *args, "--json"]), fragment)
    assert list(tmp_path.iterdir()) == []


def test_bad_input_in_a_fresh_process(tmp_path: Path):
    """The same promise end to end, through ``python -m dolfinx_cell``: the exit status and
    everything on the real stdout and stderr, up to the interpreter's exit."""
    r = cli("sphere", "--nu", "0.5", "--json", cwd=tmp_path)
    _one_error_line(r.returncode, r.stdout, r.stderr, "nu=0.5")
    assert list(tmp_path.iterdir()) == []


def test_bad_input_with_out_writes_nothing(cli_main, tmp_path: Path):
    status, _, err = cli_main(["sphere", "--nu", "0.5", "--out", str(tmp_path / "out")])
    assert status == 2 and "nu=0.5" in err
    assert list(tmp_path.iterdir()) == []


def test_unwritable_out(cli_main, tmp_path: Path):
    blocker = tmp_path / "afile"  # a file where a folder is needed: unwritable even for root
    blocker.write_text("x")
    status, out, err = cli_main(["sphere", "--out", str(blocker / "out")])
    _one_error_line(status, out, err, "output folder")
    assert "not writable" in err and str(blocker / "out") in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_unknown_scene_and_help(cli_main, capfd):
    _one_error_line(*cli_main(["nosuch"]), "nosuch")
    for argv, needles in ((["--help"], ("sphere",)), (["sphere", "--help"], ("--nu", "--json"))):
        with pytest.raises(SystemExit) as done:  # argparse's help: exit status 0
            cli_main(argv)
        assert done.value.code in (0, None)
        out = capfd.readouterr().out
        assert all(n in out for n in needles), (argv, out)


def test_good_run_json(cli_main, tmp_path: Path):
    status, stdout, stderr = cli_main(["sphere", "--n", "4", "--nu", "0.49", "--json"])
    assert status == 0, stderr
    out = json.loads(stdout)  # exactly one JSON object on stdout (file descriptor 1)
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


def test_good_run_with_out(cli_main, tmp_path: Path):
    out = tmp_path / "res"
    status, _, stderr = cli_main(["sphere", "--n", "2", "--h", "0.5", "--degree", "2", "--G",
                                  "3", "--out", str(out)])
    assert status == 0, stderr
    assert [p.name for p in tmp_path.iterdir()] == ["res"]
    assert sorted(p.name for p in out.iterdir()) == [
        "sphere.csv", "sphere.h5", "sphere.json", "sphere.xdmf"]
    summary = json.loads((out / "sphere.json").read_text())
    assert summary["G"] == 3.0 and summary["degree"] == 2
    assert summary["E"] == pytest.approx(2 * 3.0 * (1 + summary["nu"]), rel=1e-15)


def test_progress_goes_to_stderr(cli_main):
    """--progress reports steps on stderr; stdout still holds exactly one JSON object."""
    status, stdout, stderr = cli_main(["block", "--model", "sls", "--dt", "1", "--t-end", "20",
                                       "--progress", "--json", "--series"])
    assert status == 0, stderr
    steps = [ln for ln in stderr.splitlines() if ln.startswith("[block] step ")]
    assert steps and steps[-1].startswith("[block] step 21/21 ")  # 20 steps + the jump step
    out = json.loads(stdout)
    assert len(out["t"]) == 22 and out["counters"]["solves"] == 21  # one line per state
