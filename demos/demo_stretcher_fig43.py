"""Fig. 4.3: the α sweep (0, 1, 2.5, 5, 10) — strain curves and the k(ρ), η1(ρ) profiles.

Table 4.2 (2.5 s fit), 2.5 s load, n = 18, 20 % cortex, exponential profile.
Run: ``python demos/demo_stretcher_fig43.py`` (``DOLFINX_CELL_QUICK=1`` for a coarse run).
"""

from __future__ import annotations

import numpy as np
from stretcher_common import base_params, out_dir, plot_curves, say, summary

from dolfinx_cell.fields import RadialProfile
from dolfinx_cell.scenes.stretcher import PARAMETER_SETS, run_stretcher

ALPHAS = (0.0, 1.0, 2.5, 5.0, 10.0)


def profiles(fig, p, key: str, idx: int, label: str, panel: int, values) -> None:
    ax = fig.add_subplot(1, 3, panel)
    rho = np.linspace(0, 1, 201)
    ps = PARAMETER_SETS[p.params]
    for v in values:
        prof = RadialProfile(ps["cortex"][idx], ps["cyto"][idx], p.rho_c, **{key: v}) \
            if key == "alpha" else RadialProfile(ps["cortex"][idx], ps["cyto"][idx], p.rho_c,
                                                 p.alpha, v)
        ax.plot(rho, prof.evaluate(rho), label=f"{key}={v}")
    ax.set_xlabel("ρ")
    ax.set_ylabel(label)


def main() -> dict:
    folder = out_dir("stretcher_fig43")
    rows, curves = [], []
    for a in ALPHAS:
        p = base_params(alpha=a, params="table42-2.5s", t_load=2.5, n=18)
        r = run_stretcher(p)
        rows.append({"alpha": a, "peak_strain_axis": r["peak_strain_axis"],
                     "residual_strain_axis": r["residual_strain_axis"],
                     "wall_time": r["wall_time"]})
        curves.append((f"α = {a:g}", r["times"], r["strain_axis"]))
        say(f"alpha={a:5.1f}  peak={r['peak_strain_axis']:.5f}  "
            f"residual={r['residual_strain_axis']:.5f}  ({r['wall_time']:.1f} s)")

    def extra(fig):
        profiles(fig, p, "alpha", 0, "k (Pa)", 2, ALPHAS)
        profiles(fig, p, "alpha", 1, "η1 (Pa s)", 3, ALPHAS)

    plot_curves(folder / "fig43.png", curves, extra=extra)
    out = {"figure": "4.3", "params": "table42-2.5s", "n": 18, "t_load": 2.5, "rows": rows}
    summary(folder, out)
    return out


if __name__ == "__main__":
    main()
