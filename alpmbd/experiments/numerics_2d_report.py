"""The 2-D study's outputs beside the figures: the learning curve CSV, the policy file, the summaries and claims."""

from __future__ import annotations

import csv
import io as _stdlib_io
from pathlib import Path

import numpy as np

from alpmbd import io
from alpmbd.adaptive.distributions import ScheduleDist
from alpmbd.experiments.numerics_2d_config import SUCCESS_RADIUS


def write_policy(path: Path, params: ScheduleDist) -> None:
    """The learned distribution's ``logits``, ``mean``, ``log_std`` as an ``.npz`` (no pickle)."""
    arrays = {name: np.asarray(getattr(params, name)) for name in ("logits", "mean", "log_std")}
    io.atomic_write(path, lambda f: np.savez(f, **arrays))


def write_curve_csv(rows: list[dict], path: str | Path) -> None:
    """The learning curve as CSV: one row per (method, training seed, update), columns in first-seen order."""
    fields: list[str] = []
    for row in rows:
        for k in row:
            if k not in fields:
                fields.append(k)
    buffer = _stdlib_io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=fields)
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k, "") for k in fields})
    io.write_text(path, buffer.getvalue())


def across(runs: list[dict]) -> dict:
    """Median, min and max over training seeds of the learned parameters and the evaluation metrics; ``train_seeds``."""
    keys = [k for k in runs[0]["learned"]]
    out = {}
    for k in keys:
        vals = np.asarray([r["learned"][k] for r in runs], dtype=float)
        out[k] = {"median": float(np.median(vals)), "min": float(vals.min()), "max": float(vals.max())}
    for k in ("augmented_reward", "quality_mean", "objective_mean", "feasible_rate", "success_rate", "distance_mean"):
        vals = np.asarray([r["evaluation"][k] for r in runs], dtype=float)
        out[k] = {"median": float(np.median(vals)), "min": float(vals.min()), "max": float(vals.max())}
    out["train_seeds"] = len(runs)
    return out


def claims(payload: dict) -> dict[str, bool]:
    """The paper's claims checked on the primary run's evaluation (ALP vs AVP)."""
    alp, avp = payload["methods"]["alp"], payload["methods"]["avp"]
    ea, ev = alp["evaluation"], avp["evaluation"]
    acr_a, acr_v = alp["across_train_seeds"], avp["across_train_seeds"]
    return {
        "ALP's evaluated reward q - w_T T / T_max is at least AVP's": ea["augmented_reward"] >= ev["augmented_reward"],
        "ALP's final solution is at least as good as AVP's (mean J)": ea["objective_mean"] <= ev["objective_mean"],
        "ALP uses no more levels than AVP (learned T)": ea["T"] <= ev["T"],
        "ALP's last level is more concentrated near the optimum": ea["last_level_near_optimum"]
        > ev["last_level_near_optimum"],
        "across training seeds, ALP's median learned T <= AVP's": acr_a["T"]["median"] <= acr_v["T"]["median"],
        "across training seeds, ALP's median quality >= AVP's": acr_a["quality_mean"]["median"]
        >= acr_v["quality_mean"]["median"],
        "across training seeds, ALP's median evaluated reward >= AVP's": acr_a["augmented_reward"]["median"]
        >= acr_v["augmented_reward"]["median"],
    }


def format_summary(payload: dict) -> str:
    """A short table: learned parameters (ours, the paper's) and final quality per method."""
    lines = [
        f"{'method':<8} {'learned (ours)':<34} {'paper reported':<34} {'mean J':>7} {'feasible':>8} "
        f"{'success':>7} {'dist':>6} {'q-w_T*T/T_max':>13}"
    ]
    for kind in ("alp", "avp"):
        rec = payload["methods"][kind]
        ours = ", ".join(f"{k}={v:.3g}" for k, v in rec["learned"].items())
        paper = ", ".join(f"{k}={v:.3g}" for k, v in rec["paper_learned"].items())
        ev = rec["evaluation"]
        lines.append(
            f"{rec['label']:<8} {ours:<34} {paper:<34} {ev['objective_mean']:>7.3f} {ev['feasible_rate']:>8.0%} "
            f"{ev['success_rate']:>7.0%} {ev['distance_mean']:>6.3f} {ev['augmented_reward']:>13.3f}"
        )
    x0, x1 = payload["optimum"]
    lines.append(
        f"(mean over {payload['methods']['alp']['evaluation']['eval_seeds']} solves of each learned policy's mode; "
        f"constrained optimum ({x0:.4f}, {x1:.4f}), J* = {payload['problem']['J_optimum']:.4f}; "
        f"success = within {SUCCESS_RADIUS} of it)"
    )
    for claim, holds in payload["claims"].items():
        lines.append(f"  {'holds' if holds else 'FAILS'}: {claim}")
    return "\n".join(lines)
