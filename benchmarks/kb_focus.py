"""Focusing blop's KB beamline by its two benders: how many measurements each method needs.

The machine is NSLS-II blop's own simulated KB beamline in xrt (``benchmarks.compare_xrt.blop_model``:
xrt's ToroidMirror and blop's geometry), measured on fixed source rays: a measurement sets the two
meridional radii (R1 vertical, R2 horizontal, mm) and reads the spot's 2-sigma half-widths a, b (mm)
and the flux (the fraction of rays on blop's 1.2 x 0.9 mm screen). The objective is the best focus
with the flux kept: the smallest a + b among readings with flux >= 0.99 (a spot the screen cuts reads
small, so it is penalised: ``a + b + 10 mm x (0.99 - flux)``). From ``--starts`` random bender settings
in blop's tutorial ranges (R1 25 000-45 000 mm, R2 15 000-35 000 mm), each method has ``--budget``
measurements; a start counts as reached at the first measurement (the start's own reading is the first)
within 5 % of the best achievable a + b, which is found once on the machine (a grid and a simplex).

* ``model``: the twin's model-based aligner (``rl.aligners.ModelAligner``), its model ``kb_blop.yaml``
  (the exact torus, not xrt's), aiming at the model's own best focus and correcting the model online
  from each measurement;
* ``nelder-mead``: scipy's simplex from the start (initial steps a tenth of each range);
* ``blop``: blop's Ax agent (Bayesian optimisation) on ophyd devices of the same machine, told the
  start's reading first.

Writes ``results/kb_focus/`` (``--out``): ``table.md``, ``measurements.csv`` (every reading) and
``measurements.png``. Run: ``python -m benchmarks.kb_focus --starts 100``; ``--quick`` for a check.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np
import yaml

import optics_twin
from optics_twin.errors import OpticsTwinError, error_exit
from optics_twin.extras import require
from optics_twin.schema import parse_beamline

BEAMLINE = Path(__file__).resolve().parents[1] / "beamlines" / "kb_blop.yaml"
LOW, HIGH = np.array([25_000.0, 15_000.0]), np.array([45_000.0, 35_000.0])  # blop's tutorial ranges (mm)
MIN_FLUX = 0.99
WITHIN = 0.05  # of the best achievable a + b


def focus_score(a, b, flux):
    """The objective (mm): a + b, with a spot the screen cuts (flux < 0.99) penalised."""
    return a + b + 10.0 * np.maximum(0.0, MIN_FLUX - flux)


class XrtMachine:
    """blop's xrt model measured on the twin's source rays: ``measure(R1, R2) -> (a, b, flux)``, mm."""

    def __init__(self, n_rays: int = 4096):
        from benchmarks.compare_xrt import TWIN_TO_XRT, _xrt, blop_model

        beamline = optics_twin.load(BEAMLINE)
        origins, directions = (t.numpy() for t in beamline.rays(n_rays))
        self._source = (TWIN_TO_XRT @ origins, TWIN_TO_XRT @ directions)
        self._beam_class = _xrt()[4].Beam
        self.m1, self.m2, self.screen = blop_model()
        self.n_rays = n_rays
        self.name = "blop's xrt model"

    def measure(self, r1: float, r2: float) -> tuple[float, float, float]:
        self.m1.R, self.m2.R = float(r1), float(r2)
        beam = self._beam_class(nrays=self.n_rays)
        (beam.x[:], beam.y[:], beam.z[:]), (beam.a[:], beam.b[:], beam.c[:]) = self._source
        beam.state[:] = 1
        beam.E[:] = 9000.0
        after, _ = self.m1.reflect(beam)
        after, _ = self.m2.reflect(after)
        local = self.screen.expose(after)
        good = (local.state == 1) & (np.abs(local.x) <= 0.6) & (np.abs(local.z) <= 0.45)
        flux = good.mean()
        if good.sum() < 3:
            return 0.0, 0.0, float(flux)
        return 2 * float(local.x[good].std()), 2 * float(local.z[good].std()), float(flux)


class TwinMachine:
    """The twin itself as the machine (where xrt is not installed): the same readings from kb_blop.yaml."""

    def __init__(self, n_rays: int = 4096):
        self.beamline = optics_twin.load(BEAMLINE)
        self.nominal = np.array([d.nominal for d in self.beamline.dofs])
        self.n_rays = n_rays
        self.name = "the twin (kb_blop.yaml)"

    def measure(self, r1: float, r2: float) -> tuple[float, float, float]:
        states, valid = self.beamline.state(np.array([[r1, r2]]) - self.nominal, n_rays=self.n_rays, flux=True)
        return float(states[0, 2]), float(states[0, 3]), float(states[0, 4])


def best_focus(measure, grid: int = 21, measure_many=None) -> tuple[np.ndarray, float]:
    """The smallest objective on the machine: the best of a grid, polished by Nelder-Mead (not counted).
    ``measure_many``: (n, 2) radii -> (n, 3) readings at once, where the machine can batch."""
    from scipy.optimize import minimize

    r1s, r2s = np.linspace(LOW[0], HIGH[0], grid), np.linspace(LOW[1], HIGH[1], grid)
    if measure_many is not None:
        points = np.stack(np.meshgrid(r1s, r2s, indexing="ij"), -1).reshape(-1, 2)
        values = focus_score(*measure_many(points).T).reshape(grid, grid)
    else:
        values = np.array([[focus_score(*measure(r1, r2)) for r2 in r2s] for r1 in r1s])
    best = np.unravel_index(values.argmin(), values.shape)
    start = np.array([r1s[best[0]], r2s[best[1]]])
    result = minimize(
        lambda q: focus_score(*measure(*np.clip(q, LOW, HIGH))),
        start,
        method="Nelder-Mead",
        options={"xatol": 1.0, "fatol": 1e-7, "initial_simplex": [start, start + [200, 0], start + [0, 200]]},
    )
    q = np.clip(result.x, LOW, HIGH)
    return q, float(focus_score(*measure(*q)))


def model_beamline():
    """kb_blop.yaml with a bender move per action as long as its whole range (a focus search, not an agent's
    steps): the model the model-based aligner plans with."""
    raw = yaml.safe_load(BEAMLINE.read_text())
    for element in raw["elements"]:
        for dof in element["adjust"].values():
            dof["step"] = dof["range"][1] - dof["range"][0]
    return optics_twin.Beamline(parse_beamline(raw, str(BEAMLINE)), str(BEAMLINE))


def run_model(machine, starts, budget: int, stop_at: float | None = None):
    """The model-based aligner from each start; readings (starts, budget, 3) of (a, b, flux). A start that
    reaches 5 % of the best a + b (``stop_at``, mm; found on the machine if not given) stops there, as an
    operator would, and its later readings repeat its last (the counts are unchanged by it)."""
    from optics_twin.backends import RaytraceBackend
    from rl.aligners import ModelAligner
    from rl.env import AlignmentTask

    model = model_beamline()
    nominal = np.array([d.nominal for d in model.dofs])

    def readings(radii):  # the model's (a, b, flux) at radii (n, 2) mm
        return model.state(np.atleast_2d(radii) - nominal, flux=True)[0][:, 2:]

    target_q, _ = best_focus(lambda r1, r2: tuple(readings([r1, r2])[0]), grid=41, measure_many=readings)
    target = model.state((target_q - nominal)[None])[0][0]
    task = AlignmentTask(RaytraceBackend(model))
    best_q, best = best_focus(machine.measure) if stop_at is None else (None, stop_at)
    readings = np.zeros((len(starts), budget, 3))
    for i, start in enumerate(starts):
        aligner = ModelAligner(model)
        q = start - nominal
        a, b, flux = machine.measure(*start)
        state = np.array([[*_centre(model, q), a, b]])
        aligner.reset(task, q[None], state, target[None])
        readings[i, 0] = a, b, flux
        for k in range(1, budget):
            if flux >= MIN_FLUX and a + b <= (1 + WITHIN) * best:
                readings[i, k:] = readings[i, k - 1]
                break
            action = aligner.propose(np.ones(1, bool))
            q = np.clip(q + action[0] * task.steps_per_action, task.low, task.high)
            a, b, flux = machine.measure(*(q + nominal))
            readings[i, k] = a, b, flux
            state = np.array([[*_centre(model, q), a, b]])
            aligner.observe(np.ones(1, bool), q[None], state, np.array([flux > 0]))
    return readings


def _centre(model, q):
    """The spot's centre as the model puts it (the machine reports widths; the aligner also reads a centre,
    which the benders barely move)."""
    return model.state(q[None])[0][0, :2]


def run_nelder_mead(machine, starts, budget: int):
    from scipy.optimize import minimize

    readings = np.full((len(starts), budget, 3), np.nan)
    for i, start in enumerate(starts):
        seen = []

        def objective(q, seen=seen):
            if len(seen) >= budget:
                return 1e9
            reading = machine.measure(*np.clip(q, LOW, HIGH))
            seen.append(reading)
            return focus_score(*reading)

        simplex = [start, start + [0.1 * (HIGH[0] - LOW[0]), 0.0], start + [0.0, 0.1 * (HIGH[1] - LOW[1])]]
        minimize(objective, start, method="Nelder-Mead", options={"maxfev": budget, "initial_simplex": simplex})
        readings[i, : len(seen)] = np.array(seen)[:budget]
    return readings


def run_blop(machine, starts, budget: int):
    """blop's Ax agent on ophyd devices of the machine: two motors (the radii, mm) and a camera."""
    from blop.ax import Agent, Objective, RangeDOF
    from bluesky import RunEngine
    from ophyd import Component, Device, Kind, Signal
    from ophyd.positioner import SoftPositioner
    from ophyd.status import DeviceStatus

    class FocusCamera(Device):
        a = Component(Signal, value=0.0, kind=Kind.hinted)
        b = Component(Signal, value=0.0, kind=Kind.hinted)
        flux = Component(Signal, value=0.0, kind=Kind.hinted)
        focus = Component(Signal, value=0.0, kind=Kind.hinted)

        def __init__(self, *args, motors, **kwargs):
            super().__init__(*args, **kwargs)
            self.motors = motors

        def trigger(self):
            status = DeviceStatus(self)
            a, b, flux = machine.measure(*(m.position for m in self.motors))
            for name, value in (("a", a), ("b", b), ("flux", flux), ("focus", focus_score(a, b, flux))):
                getattr(self, name).put(float(value))
            status.set_finished()
            return status

    import logging

    for name in list(logging.root.manager.loggerDict):
        if name.startswith(("ax", "blop", "bluesky")):
            logging.getLogger(name).setLevel(logging.WARNING)
    engine = RunEngine({}, call_returns_result=True)
    readings = np.full((len(starts), budget, 3), np.nan)
    for i, start in enumerate(starts):
        motors = [
            SoftPositioner(name=n, limits=(lo, hi), init_pos=float(s), egu="mm")
            for n, lo, hi, s in zip(("R1", "R2"), LOW, HIGH, start, strict=True)
        ]
        camera = FocusCamera(name="camera", motors=motors)
        rows: dict[str, list] = {}
        current = {}

        def collect(name, doc, rows=rows, current=current):
            if name == "start":
                current["uid"] = doc["uid"]
                rows[doc["uid"]] = {"order": doc.get("blop_acquisition_order", []), "data": []}
            elif name == "event" and "camera_focus" in doc["data"]:
                rows[current["uid"]]["data"].append(doc["data"])

        def evaluate(uid, suggestions, rows=rows):
            run = rows[uid]
            return [
                {"_id": sid, "focus": row["camera_focus"]} for sid, row in zip(run["order"], run["data"], strict=False)
            ]

        dofs = [
            RangeDOF(actuator=m, bounds=(float(lo), float(hi)), parameter_type="float")
            for m, lo, hi in zip(motors, LOW, HIGH, strict=True)
        ]
        agent = Agent(
            sensors=[camera],
            dofs=dofs,
            objectives=[Objective(name="focus", minimize=True)],
            evaluation_function=evaluate,
        )
        a, b, flux = machine.measure(*start)
        agent.ingest([{"R1": float(start[0]), "R2": float(start[1]), "focus": focus_score(a, b, flux)}])
        token = engine.subscribe(collect)
        try:
            engine(agent.optimize(iterations=budget - 1))
        finally:
            engine.unsubscribe(token)
        measured = [(a, b, flux)] + [
            (r["camera_a"], r["camera_b"], r["camera_flux"]) for run in rows.values() for r in run["data"]
        ]
        readings[i, : min(budget, len(measured))] = np.array(measured)[:budget]
    return readings


METHODS = {"model": run_model, "nelder-mead": run_nelder_mead, "blop": run_blop}


def reached_at(readings: np.ndarray, best: float) -> np.ndarray:
    """Per start, the 1-based measurement at which a + b came within 5 % of ``best`` with the flux kept (0: never)."""
    a, b, flux = readings[..., 0], readings[..., 1], readings[..., 2]
    good = (flux >= MIN_FLUX) & (a + b <= (1 + WITHIN) * best)
    first = np.argmax(good, axis=1) + 1
    return np.where(good.any(1), first, 0)


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--starts", type=int, default=100, help="random starting bender settings")
    parser.add_argument("--budget", type=int, default=30, help="measurements per start (its own reading first)")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=list(METHODS))
    parser.add_argument("--blop-starts", type=int, default=None, help="fewer starts for blop (default: --starts)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the starts")
    parser.add_argument("--rays", type=int, default=4096)
    parser.add_argument("--machine", choices=["xrt", "twin"], default="xrt")
    parser.add_argument("--out", default="results/kb_focus", help="folder for table.md, measurements.csv/png")
    parser.add_argument("--quick", action="store_true", help="3 starts, budget 8: a check that it runs")
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.quick:
        args.starts, args.budget, args.blop_starts = 3, 8, 2
    try:
        if "blop" in args.methods and args.blop_starts:
            require("bluesky", "benchmarks.kb_focus's blop agent (or --methods model nelder-mead)")
        machine = XrtMachine(args.rays) if args.machine == "xrt" else TwinMachine(args.rays)
    except OpticsTwinError as error:
        return error_exit(error)
    rng = np.random.default_rng(args.seed)
    starts = rng.uniform(LOW, HIGH, (args.starts, 2))
    t0 = time.perf_counter()
    best_q, best = best_focus(machine.measure)
    print(
        f"machine: {machine.name}; best achievable a + b {best:.5f} mm at R1 {best_q[0]:.0f}, R2 {best_q[1]:.0f} mm "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, rows = {}, []
    for method in args.methods:
        chosen = starts[: args.blop_starts] if method == "blop" and args.blop_starts else starts
        t0 = time.perf_counter()
        extra = {"stop_at": best} if method == "model" else {}
        readings = METHODS[method](machine, chosen, args.budget, **extra)
        wall = time.perf_counter() - t0
        at = reached_at(readings, best)
        results[method] = (readings, at, wall)
        for i, start in enumerate(chosen):
            for k, (a, b, flux) in enumerate(readings[i]):
                rows.append((method, i, start[0], start[1], k + 1, a, b, flux))
        reached = at[at > 0]
        print(
            f"{method:>12}: {len(chosen)} starts, within 5 % in <= 5 measurements {np.mean((at > 0) & (at <= 5)):.2f}, "
            f"at all {np.mean(at > 0):.2f}, median {np.median(reached) if len(reached) else float('nan'):.1f} "
            f"measurements ({wall:.0f} s)"
        )
    with open(out / "measurements.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["method", "start", "R1_start_mm", "R2_start_mm", "measurement", "a_mm", "b_mm", "flux"])
        writer.writerows(rows)
    write_table(out, results, best, best_q, machine.name, args)
    plot(out, results, best)
    print(f"wrote {out / 'table.md'}, {out / 'measurements.csv'}, {out / 'measurements.png'}")
    return 0


def write_table(out: Path, results, best, best_q, machine_name, args) -> None:
    lines = [
        f"# Focusing blop's KB beamline by its benders ({machine_name})",
        "",
        f"Best achievable a + b {best:.5f} mm (flux >= {MIN_FLUX}) at R1 {best_q[0]:.0f} mm, R2 {best_q[1]:.0f} mm. "
        f"Starts uniform in R1 {LOW[0]:.0f}-{HIGH[0]:.0f}, R2 {LOW[1]:.0f}-{HIGH[1]:.0f} mm (seed {args.seed}); "
        f"budget {args.budget} measurements, the start's reading the first; {args.rays} rays per measurement.",
        "",
        "| method | starts | within 5 % in <= 5 measurements | within 5 % in the budget | median measurements"
        " (reached) | wall s |",
        "|---|---|---|---|---|---|",
    ]
    for method, (_, at, wall) in results.items():
        reached = at[at > 0]
        median = f"{np.median(reached):.1f}" if len(reached) else "-"
        quick, ever = np.mean((at > 0) & (at <= 5)), np.mean(at > 0)
        lines.append(f"| {method} | {len(at)} | {quick:.2f} | {ever:.2f} | {median} | {wall:.0f} |")
    (out / "table.md").write_text("\n".join(lines) + "\n")


def plot(out: Path, results, best) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for method, (readings, _, _) in results.items():
        score = focus_score(readings[..., 0], readings[..., 1], readings[..., 2])
        running = np.fmin.accumulate(np.where(np.isnan(score), np.inf, score), axis=1) / best - 1
        k = np.arange(1, readings.shape[1] + 1)
        ax.plot(k, np.median(running, 0), label=f"{method} (median)")
        ax.fill_between(k, np.percentile(running, 10, 0), np.percentile(running, 90, 0), alpha=0.2)
    ax.axhline(WITHIN, color="k", lw=0.8, ls="--", label="5 % of the best")
    ax.set_yscale("log")
    ax.set_xlabel("measurements")
    ax.set_ylabel("best (a + b) so far / best achievable - 1")
    ax.set_title("blop's KB beamline: focusing by the benders")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "measurements.png", dpi=120)


if __name__ == "__main__":
    sys.exit(main())
