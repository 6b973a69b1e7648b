"""Regenerate Tables 5.2–5.4 (tapered micropipette) and the half-angle sensitivity.

Runs the passive model and the temporal model (τ = 10, 15, 20 s) with the pressure
step 25 → 50 and 25 → 75 dyn/cm² (the 25 dyn/cm² row is the end of the first level),
then the passive model at several taper half-angles. Writes ``tables.md`` and
``tables.json`` into ``$DOLFINX_CELL_OUT`` (default ``out/pipette``), plus the files of
one run (CSV/JSON series, XDMF, PNG shapes). ``DOLFINX_CELL_QUICK=1``: coarse and short.

    PYTHONPATH=. python3 demos/demo_pipette.py
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import replace
from pathlib import Path

from mpi4py import MPI

from dolfinx_cell.scenes.pipette import PipetteParams, ValidityStop, run_pipette

EXP = {"disp": {25: 35.12, 50: 43.7, 75: 48.7}, "D": {25: 13.0, 50: 15.5, 75: 17.7}}
THESIS = {  # Tables 5.2–5.4
    "passive": {"disp": {25: 31.30, 50: 40.13, 75: 45.15}, "D": {25: 12.31, 50: 14.44, 75: 16.11}},
    10.0: {"disp": {25: 35.24, 50: 45.69, 75: 51.05}, "D": {25: 13.15, 50: 16.25, 75: 18.66}},
    15.0: {"disp": {25: 34.27, 50: 44.99, 75: 50.55}, "D": {25: 12.93, 50: 15.97, 75: 18.39}},
    20.0: {"disp": {25: 33.62, 50: 44.55, 75: 50.21}, "D": {25: 12.78, 50: 15.82, 75: 18.22}},
}


def levels(base: PipetteParams, runs: list | None = None) -> dict[int, dict]:
    """{ΔP: level} at the end of each level, from the 50 and 75 runs.

    A level is {"disp", "D", "valid", "max_strain"}, or {"stopped": reason, "t": time} when
    the run stopped (inversion or apex) before the level's end. ``runs`` collects the
    validity summary of every run.
    """
    out: dict[int, dict] = {}
    for dp in (50.0, 75.0):
        try:
            r = run_pipette(replace(base, dp=dp))
        except ValidityStop as stop:
            r = stop.result
        for lv in r["levels"]:
            out[int(round(lv["dp_dyn_cm2"]))] = {
                "disp": lv["displacement_um"], "D": lv["deformed_length_um"],
                "valid": lv["small_strain_valid"], "max_strain": lv["max_strain"]}
        if r["stopped"]:
            why = "inverted" if "inverted" in r["stopped"] else "past the apex"
            out[int(dp)] = {"stopped": why, "t": r["series"][-1]["t"]}
        if runs is not None:
            runs.append({"model": base.model, "tau": base.tau, "alpha": base.half_angle_deg,
                         "dp": dp, "max_strain": r["max_strain"],
                         "exceeded_at": r["strain_limit_exceeded_at_s"],
                         "stopped": r["stopped"], "run_time_s": r["run_time_s"]})
    return out


def pct(a: float, b: float) -> str:
    return f"{100 * (a / b - 1):+.1f} %"


def cell(lv: dict, key: str, exp: float | None = None) -> str:
    """'value | err' (err only with ``exp``); † marks a result outside small strain."""
    if "stopped" in lv:
        txt = f"stopped, {lv['stopped']} at t = {lv['t']:g} s"
        return txt + (" | —" if exp is not None else "")
    v = lv[key]
    txt = f"{v:.2f}" + ("" if lv["valid"] else " †")
    return txt + (f" | {pct(v, exp)}" if exp is not None else "")


def table(title: str, cols: dict[str, dict[int, dict]], thesis: dict) -> str:
    lines = [f"### {title}", ""]
    for q, key in (("displacement (µm)", "disp"), ("deformed length D (µm)", "D")):
        hdr = "| ΔP | experiment | " + " | ".join(
            f"{c} | err | thesis {c} | err" for c in cols) + " |"
        lines += [f"**{q}**", "", hdr, "|" + "---|" * (2 + 4 * len(cols))]
        for dp in (25, 50, 75):
            e = EXP[key][dp]
            row = f"| {dp} | {e:.2f} | "
            row += " | ".join(f"{cell(v[dp], key, e)} | {thesis[c][key][dp]:.2f} | "
                              f"{pct(thesis[c][key][dp], e)}" for c, v in cols.items())
            lines.append(row + " |")
        lines.append("")
    lines.append("† the largest principal strain exceeded the small-strain limit 0.1 before "
                 "the end of the level: exact for the small-strain model, not a prediction.")
    lines.append("")
    return "\n".join(lines)


def main() -> None:
    comm = MPI.COMM_WORLD
    quick = os.environ.get("DOLFINX_CELL_QUICK") == "1"
    out = Path(os.environ.get("DOLFINX_CELL_OUT", "results"))
    base = PipetteParams(dt=2.0, h=1.2, h_surface=0.6) if quick else PipetteParams()
    t0 = time.perf_counter()
    res: dict = {"params": base.__dict__.copy(), "quick": quick}
    runs: list = []
    try:
        run_pipette(replace(base, dp=75.0), str(out / "run_dp75"), comm)
    except ValidityStop:
        pass  # its files are written up to the stop
    res["passive"] = levels(base, runs)
    taus = (10.0,) if quick else (10.0, 15.0, 20.0)
    for tau in taus:
        res[tau] = levels(replace(base, model="temporal", tau=tau), runs)
    angles = (1.5, 2.0, 3.0) if quick else (1.5, 2.0, 2.5, 3.0, 4.0)
    res["half_angle"] = {a: levels(replace(base, half_angle_deg=a), runs) for a in angles}
    res["runs"] = runs
    pen = run_pipette(replace(base, contact="penalty"))  # passive, 25 dyn/cm² only
    lag = run_pipette(base)
    res["penalty_25"] = {m: {"disp": r["displacement_um"], "D": r["deformed_length_um"],
                             "max_penetration": r["max_penetration"],
                             "run_time_s": r["run_time_s"]}
                         for m, r in (("lagrange", lag), ("penalty", pen))}
    res["run_time_s"] = time.perf_counter() - t0
    if comm.rank != 0:
        return
    md = ["# Tables 5.2–5.4 regenerated (small strain, exact frictionless contact)", "",
          f"Defaults: R = {base.radius} µm, α = {base.half_angle_deg}°, dt = {base.dt} s, "
          f"h = {base.h}/{base.h_surface} µm, P{base.degree}. Total run time "
          f"{res['run_time_s']:.0f} s.", ""]
    md.append(table("Table 5.2: passive model", {"passive": res["passive"]}, THESIS))
    md.append(table("Tables 5.3/5.4: temporal model", {t: res[t] for t in taus}, THESIS))
    md += ["### Half-angle sensitivity (passive model)", "",
           "| α (°) | disp 25 | disp 50 | disp 75 | D 25 | D 50 | D 75 |", "|---|---|---|---|---|---|---|"]
    for a, v in res["half_angle"].items():
        md.append(f"| {a} | " + " | ".join(cell(v[dp], "disp") for dp in (25, 50, 75)) + " | "
                  + " | ".join(cell(v[dp], "D") for dp in (25, 50, 75)) + " |")
    md += ["", "### Validity per run (limit: max principal |ε| ≤ 0.1)", "",
           "| model | τ | α (°) | final ΔP | max |ε| | limit first exceeded (s) | stopped | "
           "run time (s) |", "|---|---|---|---|---|---|---|---|"]
    for r in runs:
        tau = f"{r['tau']:g}" if r["model"] == "temporal" else "—"
        exc = "—" if r["exceeded_at"] is None else f"{r['exceeded_at']:g}"
        md.append(f"| {r['model']} | {tau} | {r['alpha']:g} | {r['dp']:g} | "
                  f"{r['max_strain']:.3g} | {exc} | {r['stopped'] or '—'} | "
                  f"{r['run_time_s']:.1f} |")
    md += ["", "### Penalty vs multipliers (passive, ΔP = 25 dyn/cm², t = 30 s)", "",
           "| method | displacement (µm) | D (µm) | max penetration / R | run time (s) |",
           "|---|---|---|---|---|"]
    for m, v in res["penalty_25"].items():
        md.append(f"| {m} | {v['disp']:.3f} | {v['D']:.3f} | {v['max_penetration']:.2e} | "
                  f"{v['run_time_s']:.1f} |")
    out.mkdir(parents=True, exist_ok=True)
    text = "\n".join(md) + "\n"
    tmp = out / "tables.md.tmp"
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out / "tables.md")
    tmpj = out / "tables.json.tmp"
    tmpj.write_text(json.dumps({str(k): v for k, v in res.items()}, indent=1, default=str))
    tmpj.replace(out / "tables.json")
    print(text)


if __name__ == "__main__":
    main()
