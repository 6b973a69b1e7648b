# # Chapter 5 as a prediction: calibrate the taper on one number, predict five
#
# The thesis fitted its neutrophil by hand. Here the passive Kelvin–Voigt cell of
# Table 5.1 (E = 30.3 Pa, η = 407.8 Pa·s, ν = 0.49, R = 4 µm) is solved at finite strain,
# and only the taper half-angle α — the least certain number of the set-up — is
# calibrated, on a single measurement: the aspirated displacement at the end of the
# 25 dyn/cm² level (35.12 µm). The other five measured numbers (the displacement at 50
# and 75 dyn/cm², the deformed length D at 25, 50 and 75) are then *predicted* by the
# 25 → 50 and 25 → 75 protocols, and compared with the experiment beside the thesis's
# passive model.
#
# A one-point calibration determines α but not its uncertainty (no residual is left):
# the fit says so in its flags. `DOLFINX_CELL_QUICK=1` uses a coarse mesh (h = 0.5 R,
# 0.25 R at the surface) and fixed steps of 5 s: the numbers then differ from the
# default's by the discretization error, and the calibrated row may read −0.1 % (the
# fit steps on the frozen grid of its first run, the predictions on their own fixed
# steps; their dashpot rates differ by O(Δt²)). Outputs go to
# `results/demo_pipette_calibration/`. Runs under `mpirun -n 2`.

# +
from dataclasses import replace

import numpy as np
from mpi4py import MPI

from dolfinx_cell.demo_support import out_dir, quick, quiet, say
from dolfinx_cell.errors import ValidityStop
from dolfinx_cell.fitting import Data, fit
from dolfinx_cell.fitting.output import finite
from dolfinx_cell.io import write_json
from dolfinx_cell.scenes import pipette

quiet()
comm = MPI.COMM_WORLD
out = out_dir("demo_pipette_calibration", comm)
EXP = {"disp": {25: 35.12, 50: 43.7, 75: 48.7}, "D": {25: 13.0, 50: 15.5, 75: 17.7}}
THESIS = {"disp": {25: 31.30, 50: 40.13, 75: 45.15}, "D": {25: 12.31, 50: 14.44, 75: 16.11}}
coarse = dict(h=0.5, h_surface=0.25, dt=5.0) if quick() else {}
start = pipette.PipetteParams(kinematics="finite-strain", half_angle_deg=2.0, **coarse)
# -

# ## Calibrate α on the 25 dyn/cm² displacement
#
# The data is one point, t = t_hold = 30 s. The half-angle moves the wall, not the cell's
# mesh, so the mesh is built once; its sensitivity is a central difference (a contact
# scene), two forward runs per iteration.

# +
data = Data(np.array([start.t_hold]), np.array([EXP["disp"][25]]), None, "displacement_um",
            {"t": "s", "displacement_um": "µm"}, "Table 5.2, 25 dyn/cm²")
r = fit(pipette, start, data, ["half_angle_deg"], {"half_angle_deg": (0.5, 10.0)}, comm=comm)
alpha = r.estimates["half_angle_deg"]
say(f"calibrated α = {alpha:.4f}° (start 2°): displacement {r.fitted[0]:.3f} µm against "
    f"{EXP['disp'][25]} µm; {r.iterations} iterations, {r.forward_runs} forward runs, "
    f"{r.seconds:.0f} s")
for flag in r.flags:
    say(f"  flag: {flag}")
if not (r.success and abs(r.fitted[0] / EXP["disp"][25] - 1) < 1e-3):
    raise RuntimeError(f"the calibration did not reach the measured displacement: {r.message}")
# -

# ## Predict the other five numbers
#
# `levels` of a 25 → ΔP run: the displacement and D at the end of each level.

# +
pred: dict[int, dict] = {}
for dp in (50.0, 75.0):
    try:
        res = pipette.run_pipette(replace(start, half_angle_deg=alpha, dp=dp), comm=comm)
    except ValidityStop as stop:
        res = stop.result
    for lv in res["levels"]:
        pred[int(round(lv["dp_dyn_cm2"]))] = {"disp": lv["displacement_um"],
                                               "D": lv["deformed_length_um"]}


def err(v: float, e: float) -> str:
    return f"{100 * (v / e - 1):+.1f} %"


lines = ["| quantity | ΔP | experiment | calibrated model | error | thesis passive | error |",
         "|---|---|---|---|---|---|---|"]
for key, name in (("disp", "displacement (µm)"), ("D", "D (µm)")):
    for dp in (25, 50, 75):
        e, v, t = EXP[key][dp], pred[dp][key], THESIS[key][dp]
        tag = " (calibrated)" if (key, dp) == ("disp", 25) else ""
        lines.append(f"| {name} | {dp}{tag} | {e:.2f} | {v:.2f} | {err(v, e)} | {t:.2f} | "
                     f"{err(t, e)} |")
say("\n".join(lines))
write_json(out / "calibration.json", finite({"alpha_deg": alpha, "fit": r.as_dict(),
                                             "predicted": pred, "experiment": EXP}), comm)
# -
