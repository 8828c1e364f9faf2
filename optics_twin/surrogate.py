"""The paper's learned environment, rebuilt: an MLP from DOFs to the spot state, distilled from the twin.

    python -m optics_twin.surrogate fit beamlines/system1.yaml --samples 50000 --out runs/s1.pt
    python -m optics_twin.surrogate fit beamlines/system1.yaml --data data/reference/system1_zemax.npz \\
        --out runs/s1_zemax.pt
    python -m optics_twin.surrogate report runs/s1.pt

Network (the paper's public code): DOFs scaled to [-1, 1] -> 300 -> 100 -> 50 (tanh) -> a 2-output
position head (cx, cy) and a 2-output size head (a, b), each trained with a Huber loss on standardised
targets. Beam-lost samples are not regressed as a zero spot: a third head, a logit of "beam arrives",
is trained on every sample with binary cross-entropy, and the two regression losses use only the
samples whose beam arrived. ``predict`` returns the regressed state where the logit says the beam
arrives and beam lost (zeros, ``valid`` False) elsewhere.

``--recipe paper`` fits the network as the paper's code does (``src/mock_system/SystemModel.py`` in
github.com/sygogo/alignment_beamlines_rl): every row regressed, the lost rows' zero states too, with a Huber
loss on the raw states (mm), Adam at a constant ``--lr``, the last epoch kept; such a network never says the
beam is lost. Its published settings are ``--lr 1e-3 --batch-size 64``; the DOFs' scaling is not published.

``fit`` samples DOF vectors uniformly in the YAML's ranges and traces them (``--samples``), or reads a
dataset (``--data FILE.npz`` with ``params`` and ``state``; ``--convention offsets|absolute`` says how
its params map onto the DOFs, see :mod:`optics_twin.reference`). A seeded 10 % is held out. The one
checkpoint file holds the weights, the normalisation, the DOF names and ranges, the beamline file's
SHA-256, where the samples came from, and the held-out set that ``report`` scores.

Units: DOFs mm and degrees (offsets from nominal), states mm.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from optics_twin import cli
from optics_twin.beamline import Beamline
from optics_twin.beamline import load as load_beamline
from optics_twin.checkpoint_io import check_same_beamline, read_checkpoint, require_keys, save_checkpoint
from optics_twin.errors import CheckpointError, DataError, OpticsTwinError, UsageError, error_exit
from optics_twin.reference import read_dataset

FORMAT = "optics-twin-surrogate/2"
WMAE_BINS = (0.01, 0.05, 0.1)
RECIPES = ("ours", "paper")


class SurrogateNet(nn.Module):
    """inputs -> 300 -> 100 -> 50 (tanh) -> position (2), size (2) and beam-arrives logit (1)."""

    def __init__(self, n_inputs: int, hidden=(300, 100, 50)):
        super().__init__()
        layers, width = [], n_inputs
        for h in hidden:
            layers += [nn.Linear(width, h), nn.Tanh()]
            width = h
        self.trunk = nn.Sequential(*layers)
        self.position = nn.Linear(width, 2)
        self.size = nn.Linear(width, 2)
        self.arrives = nn.Linear(width, 1)

    def forward(self, x: torch.Tensor):
        h = self.trunk(x)
        return self.position(h), self.size(h), self.arrives(h).squeeze(-1)


@dataclass
class FitConfig:
    """Training settings for :func:`fit`."""

    epochs: int = 1000
    batch_size: int = 512
    lr: float = 2e-3
    weight_decay: float = 0.0
    huber_delta: float = 1.0
    holdout: float = 0.1  # fraction held out for the report, never trained on
    validation: float = 0.1  # fraction of the rest that picks the epoch kept (early stopping)
    loss_weights: str = "wmae"  # "wmae": errors weighed in mm as WMAE weighs them; "standard": equally
    save_every: int = 25  # epochs between saves of the best network so far (with --out)
    recipe: str = "ours"  # "paper": every row regressed (zeros too), raw states, constant lr, last epoch
    seed: int = 0

    @classmethod
    def paper(cls, **changes) -> FitConfig:
        """The paper's recipe with its published settings (lr 1e-3, batch 64) and 400 epochs."""
        return cls(**{"recipe": "paper", "lr": 1e-3, "batch_size": 64, "epochs": 400, **changes})

    def __post_init__(self):
        if self.recipe not in RECIPES:
            raise UsageError(f"surrogate recipe {self.recipe!r}: expected one of {', '.join(RECIPES)}")


class Surrogate:
    """A trained surrogate: ``predict(dofs)`` in the checkpoint's DOF order (mm, degrees) -> states (mm)."""

    def __init__(self, checkpoint: dict, device=None):
        self.checkpoint = checkpoint
        self.dof_names: list[str] = list(checkpoint["dof_names"])
        self.dof_low = np.asarray(checkpoint["dof_low"], float)
        self.dof_high = np.asarray(checkpoint["dof_high"], float)
        self.state_mean = np.asarray(checkpoint["state_mean"], float)
        self.state_std = np.asarray(checkpoint["state_std"], float)
        self.device = torch.device(device or "cpu")
        self.net = SurrogateNet(len(self.dof_names)).to(self.device)
        self.net.load_state_dict(checkpoint["state_dict"])
        self.net.eval()
        # a network fitted the paper's way regressed the lost rows' zeros and has no "lost" to say
        self.never_lost = checkpoint.get("config", {}).get("recipe") == "paper"
        self._scale = torch.as_tensor(2.0 / (self.dof_high - self.dof_low), dtype=torch.float32, device=self.device)
        self._offset = torch.as_tensor(self.dof_low, dtype=torch.float32, device=self.device)
        self._mean = torch.as_tensor(self.state_mean, dtype=torch.float32, device=self.device)
        self._std = torch.as_tensor(self.state_std, dtype=torch.float32, device=self.device)

    @property
    def beamline_sha256(self) -> str:
        return self.checkpoint["beamline_sha256"]

    def check_beamline(self, beamline: Beamline) -> None:
        """Raise a clear error if ``beamline`` is not the file this surrogate was made for."""
        check_same_beamline(beamline, self.checkpoint, "surrogate")

    def heads_torch(self, dofs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """The network's heads for DOFs (n, D) mm and degrees, float32 and differentiable: the regressed states
        (n, 4) mm wherever the beam is, and the "beam arrives" logit (n,), > 0 where it says the beam arrives."""
        x = (dofs.to(self.device, torch.float32) - self._offset) * self._scale - 1.0
        position, size, logit = self.net(x)
        if self.never_lost:
            logit = torch.full_like(logit, torch.inf)
        return torch.cat([position, size], dim=-1) * self._std + self._mean, logit

    def predict_torch(self, dofs: torch.Tensor):
        """Batched torch prediction (float32): states (n, 4) mm and valid (n,) bool."""
        states, logit = self.heads_torch(dofs)
        valid = logit > 0
        return torch.where(valid[:, None], states, 0.0), valid

    def predict(self, params) -> tuple[np.ndarray, np.ndarray]:
        """States (n, 4) mm and valid (n,) for DOF offsets ``params`` (n, D) in :attr:`dof_names` order."""
        params = np.array(params, float)  # a copy: torch refuses read-only arrays
        if params.ndim != 2 or params.shape[1] != len(self.dof_names):
            raise ValueError(f"expected params of shape (n, {len(self.dof_names)}), got {params.shape}")
        with torch.no_grad():
            states, valid = self.predict_torch(torch.as_tensor(params))
        return states.double().cpu().numpy(), valid.cpu().numpy()


REQUIRED_KEYS = ("state_dict", "dof_names", "dof_low", "dof_high", "state_mean", "state_std", "beamline_sha256")


def check_fields(path, saved: dict) -> None:
    """Every field a :class:`Surrogate` reads, its type, shape and range (after the integrity check): one
    :class:`CheckpointError` naming the file and the field."""

    def bad(field: str, why: str) -> CheckpointError:
        return CheckpointError(f"{path}: surrogate checkpoint field {field}: {why}")

    names = saved["dof_names"]
    if not isinstance(names, list) or not 1 <= len(names) <= 4096 or not all(isinstance(n, str) for n in names):
        raise bad("dof_names", "expected a list of 1 to 4096 DOF names")
    sizes = {"dof_low": len(names), "dof_high": len(names), "state_mean": 4, "state_std": 4}
    for field, size in sizes.items():
        value = saved[field]
        if not isinstance(value, torch.Tensor) or tuple(value.shape) != (size,) or not value.is_floating_point():
            raise bad(field, f"expected {size} numbers (a float tensor of shape ({size},))")
    if not bool((saved["dof_high"] > saved["dof_low"]).all()):
        raise bad("dof_high", "every DOF's high must exceed its low")
    if not bool((saved["state_std"] > 0).all()):
        raise bad("state_std", "the state's standard deviations must be positive")
    digest = saved["beamline_sha256"]
    if not isinstance(digest, str) or len(digest) != 64 or any(c not in "0123456789abcdef" for c in digest):
        raise bad("beamline_sha256", "expected a 64-character hexadecimal digest")
    if not isinstance(saved["state_dict"], dict):
        raise bad("state_dict", "expected the network's weights")


def load(path: str | Path, device=None) -> Surrogate:
    """Load a surrogate checkpoint written by ``fit`` (checked; see :mod:`optics_twin.checkpoint_io`)."""
    saved = read_checkpoint(path, FORMAT, "surrogate")
    require_keys(path, saved, REQUIRED_KEYS, "surrogate")
    check_fields(path, saved)
    try:
        return Surrogate(saved, device)
    except (RuntimeError, ValueError, KeyError, TypeError) as error:
        detail = " ".join(str(error).split())[:200]
        raise CheckpointError(f"{path}: the surrogate checkpoint does not fit its network ({detail})") from None


def trace_samples(beamline: Beamline, n: int, seed: int, batch: int = 512) -> tuple[np.ndarray, ...]:
    """``n`` DOF vectors uniform in the ranges, traced in batches with a progress bar."""
    low, high = beamline.dof_bounds
    dofs = np.random.default_rng(seed).uniform(low, high, (n, len(low)))
    states, valid = np.empty((n, 4)), np.empty(n, bool)
    with torch.no_grad():
        for start in tqdm(range(0, n, batch), desc=f"tracing {beamline.name}", unit="batch", leave=False):
            states[start : start + batch], valid[start : start + batch] = beamline.state(dofs[start : start + batch])
    return dofs, states, valid


def dataset_samples(path: str | Path, beamline: Beamline, convention: str = "auto") -> tuple:
    """A dataset's samples for :func:`fit`: DOFs (mm, degrees), states (mm), beam arrived, and the ``source``
    record a checkpoint keeps (path, SHA-256, convention, size)."""
    data = read_dataset(path, beamline, convention)
    source = {
        "kind": "data",
        "path": str(path),
        "sha256": data.sha256,
        "convention": data.convention,
        "samples": len(data.dofs),
    }
    return data.dofs, data.states, data.valid, source


def error_report(predicted: np.ndarray, pred_valid: np.ndarray, states: np.ndarray, valid: np.ndarray) -> dict:
    """Held-out errors (mm) on samples whose beam arrived in truth and in the prediction."""
    both = valid & pred_valid
    err = np.abs(predicted[both] - states[both])
    w = err[:, :2].mean(1) + 2.0 * err[:, 2:].mean(1)
    if not len(w):  # nothing to score (no sample with a spot in both): say so with NaN, quietly
        w, err = np.full(1, np.nan), np.full((1, 4), np.nan)
    return {
        "samples": int(len(states)),
        "scored": int(both.sum()),
        "mae": {k: float(err[:, i].mean()) for i, k in enumerate(("cx", "cy", "a", "b"))},
        "wmae_mean": float(w.mean()),
        "wmae_fraction_below": {str(t): float((w < t).mean()) for t in WMAE_BINS},
        "validity_accuracy": float((pred_valid == valid).mean()),
    }


def _split(n: int, config: FitConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Seeded (held-out, validation, training) indices: the held-out part is never seen; the validation
    part of the rest picks the epoch to keep (early stopping)."""
    order = np.random.default_rng(config.seed).permutation(n)
    n_hold = max(1, int(round(config.holdout * n)))
    hold, rest = order[:n_hold], order[n_hold:]
    n_val = max(1, int(round(config.validation * len(rest)))) if config.validation > 0 else 0
    return hold, rest[:n_val], rest[n_val:]


def fit(
    dofs: np.ndarray,
    states: np.ndarray,
    valid: np.ndarray,
    beamline: Beamline,
    config: FitConfig,
    source: dict,
    on_best=None,
) -> dict:
    """Train a surrogate on samples; return the checkpoint dict (with its held-out report).

    The weights kept are those of the epoch with the lowest validation WMAE (mm), not the last
    epoch's: with a few thousand measured samples the network otherwise overfits. ``on_best`` (if
    given) is called with the checkpoint dict whenever the validation error improves, at most every
    ``config.save_every`` epochs, so an interrupted fit leaves its best network so far.

    ``config.recipe == "paper"``: every sample is regressed as a spot (a lost one's zero state too), on the
    raw states (mm), at a constant learning rate, and the last epoch is kept (the paper's code).
    """
    torch.manual_seed(config.seed)
    paper = config.recipe == "paper"
    if paper:
        valid = np.ones(len(states), bool)  # the paper's network regresses lost rows' zeros as spots
    hold, val, train = _split(len(dofs), config)
    if not valid[train].any():
        raise DataError("no training sample with the beam on the detector: nothing to fit")
    low, high = beamline.dof_bounds
    if paper:
        mean, std = np.zeros(4), np.ones(4)
    else:
        mean = states[train][valid[train]].mean(0)
        std = states[train][valid[train]].std(0) + 1e-9

    x = torch.as_tensor(2.0 * (dofs[train] - low) / (high - low) - 1.0, dtype=torch.float32)
    y = torch.as_tensor((states[train] - mean) / std, dtype=torch.float32)
    v = torch.as_tensor(valid[train], dtype=torch.float32)
    # per-component loss weights: "wmae" weighs errors in mm as WMAE does (0.5, 0.5, 1, 1), so the
    # network spends its capacity where the metric does; "standard" weighs standardised errors equally
    if config.loss_weights == "wmae" and not paper:
        w = np.array([0.5, 0.5, 1.0, 1.0]) * std
        w = w / w.mean()
    else:
        w = np.ones(4)
    weights = torch.as_tensor(w, dtype=torch.float32)
    net = SurrogateNet(x.shape[1])
    optimiser = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    steps_per_epoch = math.ceil(len(x) / config.batch_size)
    schedule: torch.optim.lr_scheduler.LRScheduler
    if paper:
        schedule = torch.optim.lr_scheduler.ConstantLR(optimiser, factor=1.0)
    else:
        total_steps = config.epochs * steps_per_epoch
        schedule = torch.optim.lr_scheduler.OneCycleLR(optimiser, config.lr, total_steps=total_steps)
    huber = nn.HuberLoss(delta=config.huber_delta, reduction="none")
    bce = nn.BCEWithLogitsLoss()

    def checkpoint_of(state_dict, history, best_epoch) -> dict:
        return {
            "format": FORMAT,
            "state_dict": state_dict,
            "dof_names": beamline.dof_names,
            "dof_low": low,
            "dof_high": high,
            "state_mean": mean,
            "state_std": std,
            "beamline_sha256": beamline.sha256,
            "beamline_name": beamline.name,
            "beamline_path": beamline.path,
            "source": source,
            "config": asdict(config),
            "history": list(history),
            "best_epoch": best_epoch,
            "heldout": {"dofs": dofs[hold], "states": states[hold], "valid": valid[hold]},
        }

    history, best, best_state, best_epoch, last_saved = [], np.inf, None, -1, -config.save_every
    progress = tqdm(range(config.epochs), desc="training", unit="epoch", leave=False)
    for epoch in progress:
        net.train()
        permutation = torch.randperm(len(x))
        total = 0.0
        for start in range(0, len(x), config.batch_size):
            idx = permutation[start : start + config.batch_size]
            position, size, logit = net(x[idx])
            weight = v[idx][:, None]
            denominator = weight.sum().clamp_min(1.0) * 2
            loss_position = (huber(position, y[idx, :2]) * weight * weights[:2]).sum() / denominator
            loss_size = (huber(size, y[idx, 2:]) * weight * weights[2:]).sum() / denominator
            loss = loss_position + loss_size
            if not paper:  # the paper's network has no "beam arrives" head to train
                loss = loss + 0.1 * bce(logit, v[idx])
            optimiser.zero_grad()
            loss.backward()
            optimiser.step()
            schedule.step()
            total += loss.item() * len(idx)
        history.append(total / len(x))
        if len(val) and not paper:
            candidate = Surrogate(checkpoint_of(net.state_dict(), history, epoch))
            score = error_report(*candidate.predict(dofs[val]), states[val], valid[val])["wmae_mean"]
        else:
            score = -epoch  # no validation part, or the paper's recipe: keep the last epoch
        if score < best:
            best, best_epoch = score, epoch
            best_state = {k: t.detach().clone() for k, t in net.state_dict().items()}
            if on_best is not None and epoch - last_saved >= config.save_every:
                on_best(checkpoint_of(best_state, history, best_epoch))
                last_saved = epoch
        progress.set_postfix(loss=f"{history[-1]:.2e}", val_wmae=f"{best:.4f}" if len(val) and not paper else "-")
    if best_state is None:  # the validation part never had a spot to score: keep the last epoch
        best_state, best_epoch = {k: t.detach().clone() for k, t in net.state_dict().items()}, config.epochs - 1
    checkpoint = checkpoint_of(best_state, history, best_epoch)
    model = Surrogate(checkpoint)
    checkpoint["report"] = error_report(*model.predict(dofs[hold]), states[hold], valid[hold])
    return checkpoint


def held_out_report(surrogate: Surrogate, where: str) -> dict:
    """The held-out error of ``surrogate``, scored now on the held-out samples it carries (never the figures
    it stores: a file could claim them); a network that predicts NaN or inf there is refused."""
    held = surrogate.checkpoint.get("heldout")
    if not isinstance(held, dict) or not {"dofs", "states", "valid"} <= set(held):
        raise CheckpointError(f"{where}: the surrogate carries no held-out samples (heldout: dofs, states, valid)")
    dofs, states = np.asarray(held["dofs"], float), np.asarray(held["states"], float)
    valid = np.asarray(held["valid"], bool)
    n, d = len(dofs), len(surrogate.dof_names)
    if dofs.shape != (n, d) or states.shape != (n, 4) or valid.shape != (n,) or n == 0:
        raise CheckpointError(f"{where}: held-out samples of shapes {dofs.shape}, {states.shape}, {valid.shape}")
    if not (np.isfinite(dofs).all() and np.isfinite(states).all()):
        raise CheckpointError(f"{where}: held-out samples hold NaN or inf")
    predicted, predicted_valid = surrogate.predict(dofs)
    if not np.isfinite(predicted).all():
        raise CheckpointError(f"{where}: the network predicts NaN or inf on its held-out samples")
    return error_report(predicted, predicted_valid, states, valid)


def _print_report(checkpoint: dict, file=None, where: str = "<surrogate>") -> None:
    file = file or sys.stdout
    report = held_out_report(Surrogate(checkpoint), where)
    if not checkpoint.get("report"):
        print(f"(saved while training, at epoch {checkpoint.get('interrupted_at_epoch', '?')})", file=file)
    source = checkpoint["source"]
    print(f"surrogate of {checkpoint['beamline_path']} ({checkpoint['beamline_name']}), source: {source}", file=file)
    print(f"held-out samples: {report['samples']} ({report['scored']} with the beam arriving, scored)", file=file)
    print("MAE (mm): " + "  ".join(f"{k} {v:.5f}" for k, v in report["mae"].items()), file=file)
    print(f"mean WMAE error (mm): {report['wmae_mean']:.5f}", file=file)
    fractions = "  ".join(f"< {k} mm: {100 * v:.1f} %" for k, v in report["wmae_fraction_below"].items())
    print(f"WMAE error {fractions}", file=file)
    print(f"beam-arrives classification accuracy: {100 * report['validity_accuracy']:.2f} %", file=file)


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser (also used by the docs tests to check every documented command)."""
    parser = cli.Parser(prog="python -m optics_twin.surrogate", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True, parser_class=cli.Parser)
    fit_cmd = commands.add_parser("fit", help="fit a surrogate to traced samples or to a dataset")
    fit_cmd.add_argument("beamline", help="beamline YAML file")
    fit_cmd.add_argument(
        "--out",
        required=True,
        type=cli.output_file_of(".pt"),
        help="checkpoint file to write (the best so far, as it trains)",
    )
    fit_cmd.add_argument("--samples", type=cli.at_least(20), default=50000, help="traced samples (ignored with --data)")
    fit_cmd.add_argument(
        "--data", type=cli.existing_file, help="dataset .npz with params and state, instead of tracing"
    )
    fit_cmd.add_argument(
        "--convention",
        choices=["auto", "offsets", "absolute"],
        default="auto",
        help="how the data's params map to DOFs",
    )
    fit_cmd.add_argument(
        "--save-samples",
        type=cli.output_file_of(".npz"),
        metavar="FILE.npz",
        help="also save the traced samples (params, state)",
    )
    option_types = {
        "epochs": (cli.positive_int, "training epochs (the best by validation error is kept)"),
        "batch_size": (cli.positive_int, "samples per gradient step"),
        "lr": (cli.positive_float, "peak learning rate of the one-cycle schedule"),
        "weight_decay": (cli.nonnegative_float, "Adam weight decay"),
        "huber_delta": (cli.positive_float, "Huber loss threshold, in standardised units (mm with --recipe paper)"),
        "holdout": (cli.fraction, "fraction held out for the report, never trained on"),
        "validation": (cli.fraction, "fraction of the rest that picks the epoch kept"),
        "loss_weights": (str, "wmae: errors weighed in mm as WMAE weighs them; standard: all equally"),
        "save_every": (cli.positive_int, "epochs between saves of the best network so far"),
        "recipe": (str, "ours: lost rows classified, not regressed; paper: the paper's code (every row regressed)"),
        "seed": (cli.seed, "seed of the split, the sampling and the network"),
    }
    for field, default in asdict(FitConfig()).items():
        kind, text = option_types[field]
        choices = {"loss_weights": ["wmae", "standard"], "recipe": list(RECIPES)}.get(field)
        fit_cmd.add_argument(f"--{field.replace('_', '-')}", type=kind, default=default, choices=choices, help=text)
    report_cmd = commands.add_parser("report", help="held-out error of a checkpoint against its source")
    report_cmd.add_argument("checkpoint", help="surrogate checkpoint (.pt)")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "report":
            _print_report(load(args.checkpoint).checkpoint, where=args.checkpoint)
            return 0
        beamline = load_beamline(args.beamline)
        config = FitConfig(**{f: getattr(args, f) for f in asdict(FitConfig())})
        started = time.perf_counter()
        if args.data:
            dofs, states, valid, source = dataset_samples(args.data, beamline, args.convention)
        else:
            dofs, states, valid = trace_samples(beamline, args.samples, config.seed)
            source = {"kind": "raytrace", "samples": args.samples, "seed": config.seed}
            if args.save_samples:
                np.savez_compressed(args.save_samples, params=dofs, state=states)
        sampled = time.perf_counter()

        def save_best(partial: dict) -> None:  # an interrupted fit leaves its best network so far
            partial["interrupted_at_epoch"] = len(partial["history"])
            save_checkpoint(args.out, {**partial, "report": {}, "timing_s": {}})

        checkpoint = fit(dofs, states, valid, beamline, config, source, on_best=save_best)
        checkpoint["timing_s"] = {"samples": sampled - started, "training": time.perf_counter() - sampled}
        save_checkpoint(args.out, checkpoint)
    except OpticsTwinError as error:
        return error_exit(error)
    _print_report(checkpoint)
    timing = checkpoint["timing_s"]
    print(f"samples {timing['samples']:.1f} s, training {timing['training']:.1f} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
