"""Fig. 4.8: the strain against cortical thickness (10-25 %) at n = 18, and against n (4..24).

Table 4.2 (2.5 s fit), 2.5 s load, α = 2.5; the n sweep uses a 20 % cortex.
"""

from __future__ import annotations

from stretcher_common import base_params, out_dir, plot_curves, say, summary

from dolfinx_cell.scenes.stretcher import run_stretcher

CORTEX = (0.10, 0.15, 0.20, 0.25)
NS = (4, 8, 12, 16, 20, 24)


def main() -> dict:
    folder = out_dir("stretcher_fig48")
    by_cortex, by_n, curves_c, curves_n = [], [], [], []
    for c in CORTEX:
        r = run_stretcher(base_params(params="table42-2.5s", t_load=2.5, n=18, cortex=c))
        by_cortex.append({"cortex": c, "peak_strain_axis": r["peak_strain_axis"]})
        curves_c.append((f"cortex {100 * c:.0f} %", r["times"], r["strain_axis"]))
        say(f"cortex={c:.2f} n=18  peak={r['peak_strain_axis']:.5f}")
    for n in NS:
        r = run_stretcher(base_params(params="table42-2.5s", t_load=2.5, n=n, cortex=0.2))
        by_n.append({"n": n, "peak_strain_axis": r["peak_strain_axis"]})
        curves_n.append((f"n = {n}", r["times"], r["strain_axis"]))
        say(f"cortex=0.20 n={n:2d}  peak={r['peak_strain_axis']:.5f}")
    plot_curves(folder / "fig48_cortex.png", curves_c)
    plot_curves(folder / "fig48_n.png", curves_n)
    pc = [r["peak_strain_axis"] for r in by_cortex]
    pn = [r["peak_strain_axis"] for r in by_n]
    spread_c = (max(pc) - min(pc)) / min(pc)
    spread_n = (max(pn) - min(pn)) / min(pn)
    say(f"relative spread of peak strain: cortex 10-25 % -> {spread_c:.3f}, "
        f"n 4-24 -> {spread_n:.3f}")
    out = {"figure": "4.8", "by_cortex": by_cortex, "by_n": by_n,
           "spread_cortex": spread_c, "spread_n": spread_n}
    summary(folder, out)
    return out


if __name__ == "__main__":
    main()
