"""Error-controlled time stepping: ask for a tolerance, get the steps it needs.

A :class:`~dolfinx_cell.scene.TimeGrid` with ``rtol`` set is marched by :func:`march`.

**Error estimate: step doubling.** Each move from t to t + 2h is taken twice from the
same state: as two steps of h (the result that is kept) and as one companion step of
2h. For a scheme of order p the difference of the two, divided by 2^p − 1, estimates the
error of the kept result (Richardson). The scheme is second order (exponential Maxwell
recursion, exact for a strain linear over the step; BDF2 dashpot rate), except the first
step after a load jump, where the dashpot's rate restarts with the one-step difference:
a pair containing a restart is estimated with p = 1, which is conservative. Step
doubling was chosen over a predictor-based (Milne) estimate because it needs no error
constant of the scheme: that constant differs between the exponential recursion, the
dashpot's BDF2 and their combination, and is undefined across restarts and active-set
changes, where the difference of two solves still measures what happened. Its price is
one companion solve per two kept steps, on a step length of the ladder (so usually a
cached factorization: a back-substitution and a history update).

The error is measured in the displacement, in the max norm over the dofs, relative to
the largest displacement met so far (the measure of the block benchmark's error):
a pair is accepted when ‖u₂ₕ − uₕ,ₕ‖∞ / (2^p − 1) ≤ atol + rtol · max|u|. Every
quantity is reduced over the ranks, so all ranks take the same steps.

**Controller.** A PI controller (Gustafsson; exponents 0.7/(p+1) and 0.4/(p+1), safety
0.9) proposes the next length, which is rounded down to the ladder dt·2^{k/2} and moves
at most two levels up (×2) per pair and at most eight down (÷16) per rejection. A
rejected pair restores the state saved before it (displacements, internal variables,
step lengths, contact set) and is retried shorter; a solver failure (Newton, contact) is
a rejection that halves the step. A step below ``dt_min`` fails loudly.

**The first step.** The estimate compares two solves; when both step over a transient
(h ≫ τ, e.g. the first step 1e-4 t_end of a run of 1e12 over a creep of 30) both land
on the relaxed state, agree, and the transient is skipped unseen (the values right, the
curve unresolved). A grid with ``transient_fraction`` f (every scene's grid made by
:meth:`~dolfinx_cell.scene.TimeGrid.make`) therefore starts, at t = 0 and after every
jump, from at most f·τ, τ the :func:`shortest_time_scale` of the response; the ×2 per
pair growth bound then spaces the steps at most geometrically, a log-time resolution.

**Must-hit times.** Load and parameter breakpoints, the scene's output times and t_end
are landed on exactly: when the next one is within 2.5 h, the pair is stretched or
shrunk to end on it (such a landing is the only step length off the ladder). At a load
jump the zero-length step follows, and the next pair starts again from ``dt`` with a
fresh controller, as the response after a jump starts a new transient.

**Factorizations.** With a constant law the step matrix depends on the step length only
(the dashpot uses the fixed-leading-coefficient BDF2 rate on adaptive grids, see
:mod:`dolfinx_cell.constitutive.history`), and the solver keeps the factorizations of the lengths
met
(:meth:`~dolfinx_cell.discrete.solvers.LinearSolver.select`). The restart after a jump has its
own leading coefficient 1/h, so a law with a dashpot has up to two matrices per level.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from mpi4py import MPI

from ..constitutive.materials import time_constants
from ..errors import SolverError

__all__ = ["Controller", "StepStats", "march", "shortest_time_scale"]

_GROWTH_LEVELS = 2  # most levels up per accepted pair (a factor 2)
_SHRINK_LEVELS = 8  # most levels down per rejection (a factor 16)
_LANDING = 2.5  # land on the next must-hit time when it is within this many h


@dataclass
class StepStats:
    """What an adaptive march did (identical on every rank)."""

    rtol: float  # the relative tolerance asked for
    atol: float  # the absolute tolerance asked for
    dt_first: float = 0.0  # the first step (at 0 and after each jump), base of the ladder
    time_scale: float | None = None  # the response's shortest time scale (None: unknown)
    accepted: int = 0  # steps kept (two per accepted pair, zero-length jump steps excluded)
    rejected: int = 0  # pairs rejected by the error test and retried shorter
    solver_failures: int = 0  # pairs whose solve failed (Newton, contact) and were halved
    companion_solves: int = 0  # companion steps of 2h solved for the estimates
    landings: int = 0  # pairs fitted to end on a must-hit time (off the ladder)
    dt_smallest: float = math.inf  # shortest kept step
    dt_largest: float = 0.0  # longest kept step
    max_error: float = 0.0  # largest accepted estimate, relative to max|u| (≤ rtol + …)
    sum_error: float = 0.0  # sum of the accepted estimates (a bound if errors add up)
    lengths: set[float] = field(default_factory=set)  # step lengths solved (0 included)
    matrices: set[tuple] = field(default_factory=set)  # step-matrix keys solved (constant law)

    def as_dict(self) -> dict[str, Any]:
        """The statistics as JSON-ready numbers."""
        return {"rtol": self.rtol, "atol": self.atol, "dt": self.dt_first,
                "time_scale": self.time_scale, "steps": self.accepted,
                "rejected": self.rejected, "solver_failures": self.solver_failures,
                "companion_solves": self.companion_solves, "landings": self.landings,
                "dt_smallest": self.dt_smallest if self.accepted else None,
                "dt_largest": self.dt_largest if self.accepted else None,
                "error_estimate_max": self.max_error, "error_estimate_sum": self.sum_error,
                "levels": len(self.lengths), "step_matrices": len(self.matrices)}

    def record(self, sim: Any) -> None:
        """Note the step length and matrix of the step ``sim`` just solved."""
        key = sim.history.matrix_key
        if key is not None:
            self.matrices.add(key)
            self.lengths.add(key[0])


class Controller:
    """The PI step-size controller on the ladder dt₀·2^{k/2} (see the module docstring)."""

    safety = 0.9

    def __init__(self) -> None:
        self.previous: float | None = None  # the last accepted normalized error

    def reset(self) -> None:
        """Forget the error history (after a load jump)."""
        self.previous = None

    def accepted(self, err: float, order: int) -> int:
        """Levels to move after an accepted pair with normalized error ``err`` ≤ 1."""
        q = order + 1
        e = max(err, 1e-12)
        f = self.safety * e ** (-0.7 / q)
        if self.previous is not None:
            f *= max(self.previous, 1e-12) ** (0.4 / q)
        self.previous = e
        return int(min(_GROWTH_LEVELS, max(-_SHRINK_LEVELS, math.floor(2 * math.log2(f)))))

    def rejected(self, err: float, order: int) -> int:
        """Levels to move (< 0) after a rejected pair with normalized error ``err`` > 1."""
        if not math.isfinite(err):
            return -_SHRINK_LEVELS
        f = self.safety * err ** (-1.0 / (order + 1))
        return int(max(-_SHRINK_LEVELS, min(-1, math.floor(2 * math.log2(f)))))


class _Pair:
    """One attempt from t to t + 2h: the companion, then the two kept half steps."""

    def __init__(self, sim: Any, stats: StepStats):
        self.sim, self.stats = sim, stats
        bs = sim.V.dofmap.index_map_bs
        self.owned = sim.V.dofmap.index_map.size_local * bs  # owned displacement entries
        self.start: Any = None
        self.middle: Any = None

    def _owned_u(self) -> np.ndarray:
        return self.sim.u.x.array[: self.owned]

    def _solve(self, t: float) -> int:
        """Step to ``t``; the order of that step (1 where the dashpot's rate restarted)."""
        self.sim.step(t)
        self.stats.record(self.sim)
        return 1 if self.sim.history.bdf_order == 1 else 2

    def attempt(self, t0: float, t1: float, t2: float) -> tuple[float, float, int]:
        """Solve the companion t0 → t2 and the pair t0 → t1 → t2 (state left at t2).

        Returns:
            (max |u_pair − u_companion|, max |u_pair|, order), reduced over the ranks.
        """
        sim = self.sim
        self.start = sim.snapshot()
        order = self._solve(t2)  # the companion: one step of 2h
        companion = self._owned_u().copy()
        sim.restore(self.start)
        order = min(order, self._solve(t1))  # the kept pair: two steps of h
        self.middle = sim.snapshot()
        order = min(order, self._solve(t2))
        u = self._owned_u()
        local = np.array([np.max(np.abs(u - companion), initial=0.0),
                          np.max(np.abs(u), initial=0.0)])
        glob = np.empty_like(local)
        sim.comm.Allreduce(local, glob, op=MPI.MAX)
        diff, size = glob
        return float(diff), float(size), order

    def undo(self) -> None:
        """Back to the state before the attempt."""
        self.sim.restore(self.start)


def _targets(sim: Any, grid: Any) -> tuple[list[float], set[float]]:
    """The must-hit times after 0 (sorted, t_end last) and the jump times."""
    hists = sim.histories()
    T = grid.t_end
    jumps = {t for h in hists for t in h.jumps if 0.0 <= t <= T}
    times = {t for h in hists for t in h.breakpoints if 0.0 < t <= T}
    xdmf = sim.scene.outputs.xdmf_times or ()
    times |= {float(t) for t in (*xdmf, *grid.stops) if 0.0 < t < T}
    times.add(T)
    return sorted(times), jumps


def _rises(hist: Any, t_end: float) -> list[float]:
    """The lengths of the intervals between consecutive breakpoints of ``hist``, starting
    before ``t_end``, over which its value changes (a ramp's rise; a hold is none)."""
    bps = sorted(set(hist.breakpoints))
    return [b - a for a, b in zip(bps[:-1], bps[1:])
            if a < t_end and hist.left(b) != hist(a)]


def shortest_time_scale(material: Any, histories: list[Any], t_end: float,
                        load_driven: bool = False) -> float | None:
    """The shortest time on which the response changes: the material's shortest
    relaxation or retardation time (:func:`~dolfinx_cell.constitutive.materials.time_constants`,
    at t = 0 and at every breakpoint, for remodeling) and the shortest rise of a history
    (loads, walls, parameters) within [0, t_end]. A ``load_driven`` response (tractions
    and no wall) creeps on the retardation times alone: a stiff branch's short relaxation
    (the thesis's emulation of a dashpot, τ = η/big) does not show in it and is left out.

    Returns:
        The time, or None when nothing sets one (an elastic law under step loads; a law
        whose parameters vary in space counts through its histories only).
    """
    bps = sorted({0.0} | {t for h in histories for t in h.breakpoints if 0.0 <= t <= t_end})
    taus = list(time_constants(material, bps, relaxation=not load_driven) or ())
    taus += [r for h in histories for r in _rises(h, t_end)]
    return min(taus) if taus else None


def march(sim: Any, observe: Any) -> list[float]:
    """March ``sim`` over its adaptive grid; ``observe()`` after the start and each kept
    step. Sets ``sim.stepping`` (a :class:`StepStats`).

    Returns:
        The times visited, the initial one included.

    Raises:
        SolverError: the step fell below ``dt_min``, or the run exceeded the step limit.
    """
    from ..scene import MAX_STEPS

    grid = sim.scene.time
    stats = StepStats(float(grid.rtol), float(grid.atol))
    sim.stepping = stats
    targets, jumps = _targets(sim, grid)
    if grid.transient_fraction is not None:
        stats.time_scale = shortest_time_scale(sim.scene.material, sim.histories(), grid.t_end,
                                               load_driven=sim.scene.contact is None)
    dt0 = stats.dt_first = grid.first_step(stats.time_scale)
    k_max = math.floor(2.0 * math.log2(grid.largest_step / dt0) + 1e-9)
    dt_min = grid.step_limit(dt0)
    ctrl, pair = Controller(), _Pair(sim, stats)
    sim.t = 0.0
    visited = sim.visited  # kept on the simulation, so that a failed run reports its steps
    visited[:] = [0.0]
    observe()
    if 0.0 in jumps:
        sim.step(0.0, True)
        stats.record(sim)
        visited.append(0.0)
        observe()
    k, scale, i = 0, 0.0, 0
    while sim.t < grid.t_end:
        while targets[i] <= sim.t:
            i += 1
        t0, T = sim.t, targets[i]
        h = dt0 * 2.0 ** (k / 2.0)
        landing = t0 + _LANDING * h >= T
        t2 = T if landing else t0 + 2.0 * h
        t1 = t0 + 0.5 * (t2 - t0)
        stats.companion_solves += 1
        try:
            diff, size, order = pair.attempt(t0, t1, t2)
        except SolverError as exc:
            pair.undo()
            stats.solver_failures += 1
            k -= 2
            _check_min(dt0 * 2.0 ** (k / 2.0), dt_min, t0, f"the solve failed: {exc}")
            continue
        scale = max(scale, size)
        denom = grid.atol + grid.rtol * scale
        est = diff / (2.0**order - 1.0)
        err = (0.0 if est == 0.0 else math.inf) if denom == 0.0 else est / denom
        if err > 1.0:
            pair.undo()
            stats.rejected += 1
            sim.counters.rejected_steps += 2
            k += ctrl.rejected(err, order)
            _check_min(dt0 * 2.0 ** (k / 2.0), dt_min, t0,
                       f"the error estimate is {err:.3g} times the tolerance")
            continue
        end = sim.snapshot()
        sim.restore(pair.middle)
        observe()
        sim.restore(end)
        observe()
        visited += [t1, t2]
        stats.accepted += 2
        stats.landings += int(landing)
        half = t1 - t0
        stats.dt_smallest = min(stats.dt_smallest, half, t2 - t1)
        stats.dt_largest = max(stats.dt_largest, half, t2 - t1)
        rel = est / scale if scale > 0 else 0.0
        stats.max_error = max(stats.max_error, rel)
        stats.sum_error += rel
        if stats.accepted > MAX_STEPS:
            raise SolverError(f"adaptive stepping took more than {MAX_STEPS:.0e} steps by "
                              f"t={sim.t:.6g}: loosen rtol={grid.rtol:g}")
        k = min(k + ctrl.accepted(err, order), k_max)
        if landing and T in jumps:
            sim.step(T, True)
            stats.record(sim)
            visited.append(T)
            observe()
            k = 0
            ctrl.reset()
    return visited


def _check_min(h: float, dt_min: float, t: float, why: str) -> None:
    if h < dt_min:
        raise SolverError(f"adaptive step {h:.3g} fell below dt_min={dt_min:.3g} at "
                          f"t={t:.6g}: {why}")
