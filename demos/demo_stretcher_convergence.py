"""Mesh and Δt refinement of the remodeling run and of the Fig. 4.9 maps (benchmark).

For each case, a mesh study at fixed Δt and a Δt study at fixed mesh; each row gives the
peak axial strain and the spring von Mises maximum at 2.5 s, their relative change
against the finest setting of the study, and the wall time. The finest setting is the
reference, so the change of the next-finest row is an estimate of its error (for a
convergent sequence of order ≥ 1, the error of row i is at most ~ its change against
the reference). Prints a table; writes ``summary.json``.
"""

from __future__ import annotations

from stretcher_common import QUICK, out_dir, say, summary

from dolfinx_cell.scenes.stretcher import StretcherParams, run_stretcher

CASES = {
    "remodeling": dict(params="table43", t_load=2.5, n=18, cortex=0.2),
    "fig49a": dict(params="table42-2.5s", t_load=2.5, n=24, cortex=0.2),
    "fig49b": dict(params="table42-2.5s", t_load=2.5, n=4, cortex=0.15),
}
if QUICK:
    HS, H_FIX, DTS, DT_FIX = (0.3, 0.15), 0.3, (0.1, 0.05), 0.1
else:
    HS, H_FIX, DTS, DT_FIX = (0.2, 0.1, 0.05, 0.025), 0.1, (0.04, 0.02, 0.01, 0.005), 0.01


def study(case: dict, key: str, values: tuple, fixed: dict) -> list[dict]:
    rows = []
    for v in values:
        p = StretcherParams(vm_time=2.5, **case, **fixed, **{key: v})
        r = run_stretcher(p)
        rows.append({key: v, "peak_strain_axis": r["peak_strain_axis"], "vm_max": r["vm_max"],
                     "vm_max_rho": r["vm_max_rho"], "vm_max_theta_deg": r["vm_max_theta_deg"],
                     "num_dofs": r["num_dofs"], "steps": len(r["times"]) - 1,
                     "wall_time": r["wall_time"]})
    ref = rows[-1]
    for row in rows:
        row["d_peak"] = abs(row["peak_strain_axis"] / ref["peak_strain_axis"] - 1)
        row["d_vm"] = abs(row["vm_max"] / ref["vm_max"] - 1)
    return rows


def main() -> dict:
    folder = out_dir("stretcher_convergence")
    out: dict = {}
    for name, case in CASES.items():
        mesh = study(case, "h", HS, {"dt": DT_FIX})
        time = study(case, "dt", DTS, {"h": H_FIX})
        out[name] = {"mesh": mesh, "time": time}
        for label, rows, key in (("mesh (dt=%g)" % DT_FIX, mesh, "h"),
                                 ("dt (h=%g)" % H_FIX, time, "dt")):
            say(f"\n{name}: {label}")
            say(f"{key:>7s} {'dofs':>6s} {'steps':>5s} {'peak strain':>12s} {'d_peak':>9s} "
                f"{'vm max':>9s} {'d_vm':>9s} {'rho':>6s} {'theta':>6s} {'time s':>7s}")
            for r in rows:
                say(f"{r[key]:7.4g} {r['num_dofs']:6d} {r['steps']:5d} "
                    f"{r['peak_strain_axis']:12.7f} {r['d_peak']:9.2e} {r['vm_max']:9.5f} "
                    f"{r['d_vm']:9.2e} {r['vm_max_rho']:6.3f} {r['vm_max_theta_deg']:6.1f} "
                    f"{r['wall_time']:7.1f}")
    summary(folder, {"studies": out, "h": HS, "dt": DTS, "h_fixed": H_FIX, "dt_fixed": DT_FIX})
    return out


if __name__ == "__main__":
    main()
