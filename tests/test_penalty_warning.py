"""A soft penalty is reported, not hidden (issue 20, item 17).

At β = 1 the compressed cell sinks into the plate by a tenth of the plate travel; the
summary records the largest penetration (µm, and as a fraction of the travel) and the
command line warns in one line above ``PENETRATION_LIMIT`` (1 %), exit 0. The reported
penetration is bounded by the travel itself: the pole cannot rise above z = R under a
plate pressing down, so a penetration beyond the plate's travel would be an artifact
(it was, at the axis vertex, where the boundary weight 2πr vanishes).
"""

from __future__ import annotations

import json

import pytest

from dolfinx_cell import cli
from dolfinx_cell.io import report
from dolfinx_cell.scenes import compression
from dolfinx_cell.scenes.compression import PENETRATION_LIMIT, CompressionParams

COARSE = ["--h", "0.25", "--h-surface", "0.1", "--dt", "0.25"]  # tests/test_compression.py's


def test_soft_penalty_warns_in_one_line(capsys):
    status = cli.main(["compression", "--contact", "penalty", "--penalty-factor", "1",
                       *COARSE, "--json", "--series"])
    cap = capsys.readouterr()
    assert status == 0
    r = json.loads(cap.out)
    travel = r["params"]["approach"] * r["params"]["radius"]
    pen = r["max_penetration_um"]
    assert r["penetration_of_travel"] == pytest.approx(pen / travel, rel=1e-12)
    assert r["penetration_of_travel"] > PENETRATION_LIMIT
    assert r["max_penetration"] == pytest.approx(pen / r["params"]["radius"], rel=1e-12)
    for row in r["series"]:  # no more penetration than the plate has travelled
        assert row["max_penetration_um"] <= row["travel_um"]
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and "warning:" in lines[0]
    assert "--penalty-factor" in lines[0] and "plate travel" in lines[0]


def test_default_penalty_is_quiet():
    """β = 1e3 (the default) leaves 4e-4 of the travel: no warning."""
    r = compression.run_compression(CompressionParams(contact="penalty", h=0.25,
                                                      h_surface=0.1, dt=0.25))
    assert 0 < r["penetration_of_travel"] <= PENETRATION_LIMIT
    assert list(report.warnings(r)) == []


def test_warning_text_names_the_cure():
    base = {"penetration_of_travel": 0.2, "penetration_limit": 0.01, "max_penetration_um": 0.6}
    (soft,) = report.warnings(dict(base, params={"contact": "penalty", "penalty_factor": 1.0}))
    assert "20 %" in soft and "--contact lagrange" in soft and "now 1" in soft
    (held,) = report.warnings(dict(base, params={"contact": "lagrange"}))
    assert "not held" in held
    assert list(report.warnings(dict(base, penetration_of_travel=0.005))) == []
