"""Table 4.2 / Fig. 4.6: the separate fits and the remodeling model under 0.2 s and 2.5 s loads.

n = 18, 20 % cortex, α = 2.5, exponential profile, 6 s in total.
"""

from __future__ import annotations

from stretcher_common import base_params, out_dir, plot_curves, say, summary

from dolfinx_cell.scenes.stretcher import run_stretcher

CASES = (("table42-0.2s", 0.2), ("table43", 0.2), ("table42-2.5s", 2.5), ("table43", 2.5))


def main() -> dict:
    folder = out_dir("stretcher_fig46")
    rows, curves = [], []
    for params, t_load in CASES:
        r = run_stretcher(base_params(params=params, t_load=t_load))
        rows.append({"params": params, "t_load": t_load, "peak_strain_axis": r["peak_strain_axis"],
                     "t_peak": r["t_peak"], "residual_strain_axis": r["residual_strain_axis"],
                     "wall_time": r["wall_time"]})
        curves.append((f"{params}, {t_load:g} s load", r["times"], r["strain_axis"]))
        say(f"{params:13s} t_load={t_load:3.1f}  peak={r['peak_strain_axis']:.5f} at "
            f"{r['t_peak']:.2f} s  residual={r['residual_strain_axis']:.5f}  "
            f"({r['wall_time']:.1f} s)")
    plot_curves(folder / "fig46.png", curves)
    out = {"figure": "4.6", "n": 18, "sigma0": base_params().sigma0, "rows": rows}
    summary(folder, out)
    return out


if __name__ == "__main__":
    main()
