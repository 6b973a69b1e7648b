"""Fig. 4.9: von Mises maps of the 3pF spring stress at 2.5 s, with the maximum's location.

(a) n = 24 with a 20 % cortex (normal cells), (b) n = 4 with a 15 % cortex (malignant);
Table 4.2 (2.5 s fit), 2.5 s load, α = 2.5. Writes XDMF (von_mises_spring, k, η1, η2) and PNGs.
"""

from __future__ import annotations

import math

import numpy as np
from stretcher_common import COMM, base_params, out_dir, say, summary

from dolfinx_cell.scenes.stretcher import run_stretcher

CASES = (("a_n24_cortex20", 24, 0.20), ("b_n4_cortex15", 4, 0.15))


def plot_map(path, m, res, title) -> None:
    if COMM.rank != 0:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(4.6, 4))
    tc = ax.tricontourf(m["r"], m["z"], m["vm"], levels=30)
    fig.colorbar(tc, ax=ax, label="von Mises of the spring (Pa)")
    R = res["params"]["radius"]
    ax.plot(res["vm_max_rho"] * R * math.sin(res["vm_max_theta"]),
            res["vm_max_rho"] * R * math.cos(res["vm_max_theta"]), "r*", ms=12)
    t = np.linspace(0, math.pi / 2, 100)
    rc = 1 - res["params"]["cortex"]
    ax.plot(rc * R * np.sin(t), rc * R * np.cos(t), "w--", lw=0.8)
    ax.set_aspect("equal")
    ax.set_xlabel("r (µm)")
    ax.set_ylabel("z, laser axis (µm)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    tmp.replace(path)


def main() -> dict:
    rows = []
    for name, n, cortex in CASES:
        folder = out_dir(f"stretcher_fig49/{name}")
        p = base_params(params="table42-2.5s", t_load=2.5, n=n, cortex=cortex, vm_time=2.5)
        r = run_stretcher(p, folder=folder, keep_map=True)
        m = r.pop("vm_map")
        plot_map(folder / "fig49.png", m, r, f"n = {n}, cortex {100 * cortex:.0f} %, t = 2.5 s")
        rows.append({"case": name, "n": n, "cortex": cortex, "vm_max": r["vm_max"],
                     "vm_max_rho": r["vm_max_rho"], "vm_max_theta_deg": r["vm_max_theta_deg"],
                     "rho_c": 1 - cortex, "peak_strain_axis": r["peak_strain_axis"]})
        say(f"{name}: vm_max={r['vm_max']:.4f} Pa at rho={r['vm_max_rho']:.3f} "
            f"(rho_c={1 - cortex:.2f}), theta={r['vm_max_theta_deg']:.1f} deg")
    out = {"figure": "4.9", "rows": rows}
    summary(out_dir("stretcher_fig49"), out)
    return out


if __name__ == "__main__":
    main()
