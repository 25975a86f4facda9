"""Generalization: the S-trained scheduler driving a track it never saw (paper Fig. ALP-MBD, oval).

``alpmbd generalize [--policy DIR] [--track oval] [--seeds 1] --out DIR`` drives the policy's
most likely actions on the per-step path and writes:

* ``generalization.json`` -- per step of every seed: ``T``, ``sigma_max``, distance to the
  obstacle (m, to its boundary), curvature of the reference piece, reward; and the numbers
  that check the paper's claim: Pearson correlations of ``T`` and ``sigma_max`` with
  obstacle proximity (``-distance``) and with ``|curvature|``, and the mean ``T``/``sigma_max``
  near the obstacle (within ``near_m``) versus elsewhere, and on curves versus straights;
* ``generalization.png`` -- the trajectory of seed 0 coloured by ``T`` and by ``sigma_max``;
* with ``--oracle``: ``where_compute_goes.png`` and ``generalization.json["oracle"]`` -- at every
  state of seed 0, the oracle's choice beside the policy's, and their agreement
  (:mod:`alpmbd.experiments.compute_map`);
* ``config.json``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from alpmbd import io, provenance, validation
from alpmbd.evaluation import statistics
from alpmbd.experiments import adaptive_run, command, common, compute_map, table2
from alpmbd.experiments.config_args import option
from alpmbd.policies import SHIPPED_POLICY
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import track_files


@dataclasses.dataclass(frozen=True)
class GeneralizationConfig:
    """The generalization run (the fields declared with :func:`~alpmbd.experiments.config_args.option` are
    ``alpmbd generalize``'s options).

    Attributes:
      policy: folder of the trained policy.
      track: the unseen track (``oval``).
      seeds: episodes, >= 1.
      near_m: "near the obstacle" means within this many metres of its boundary.
      seed: base seed.
      temperature: the sampler's softmax weighting temperature, > 0 (the vehicle task's 0.03).
      oracle: also ask the oracle, at every state of seed 0, what it would choose.
    """

    policy: str = option(str(SHIPPED_POLICY), "trained policy folder", metavar="DIR", shown="the shipped one")
    track: str = option("oval", "oval, s, eight, gen-<seed> or FILE.json")
    seeds: int = option(1, "episodes >= 1")
    near_m: float = 3.0
    seed: int = 0
    temperature: float = option(vehicle.TEMPERATURE, "the sampler's softmax weighting temperature > 0")
    oracle: bool = option(False, "also the oracle's choice at every state of seed 0 (where_compute_goes.png)")

    def __post_init__(self) -> None:
        track_files.resolve_track(self.track)  # a registered name, gen-<seed> or a .json file
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_positive("near_m", self.near_m)
        validation.check_positive("temperature", self.temperature)


COMMAND = "generalize"
"""The ``alpmbd`` subcommand this module registers."""
Config = GeneralizationConfig


def _split_means(values: np.ndarray, mask: np.ndarray) -> dict:
    def m(x):
        return float(np.mean(x)) if len(x) else None

    return {"inside": m(values[mask]), "outside": m(values[~mask]), "n_inside": int(mask.sum())}


def analyse(episodes: list[dict], near_m: float) -> dict:
    """Correlations and split means over all steps of all episodes."""
    T = np.concatenate([e["T"] for e in episodes]).astype(float)
    sig = np.concatenate([e["sigma_max"] for e in episodes])
    dist = np.concatenate([e["obstacle_distance"] for e in episodes])
    curv = np.abs(np.concatenate([e["curvature"] for e in episodes]))
    near = dist <= near_m
    curved = curv > 1e-6
    return {
        "corr_T_vs_obstacle_proximity": statistics.correlation(T, -dist),
        "corr_sigma_vs_obstacle_proximity": statistics.correlation(sig, -dist),
        "corr_T_vs_abs_curvature": statistics.correlation(T, curv),
        "corr_sigma_vs_abs_curvature": statistics.correlation(sig, curv),
        "T_near_obstacle_vs_elsewhere": _split_means(T, near),
        "sigma_near_obstacle_vs_elsewhere": _split_means(sig, near),
        "T_on_curves_vs_straights": _split_means(T, curved),
        "sigma_on_curves_vs_straights": _split_means(sig, curved),
    }


def run(config: GeneralizationConfig, out: Path, progress: bool = True) -> dict:
    """Drive, analyse and write the files into ``out``."""
    t2 = table2.Table2Config(
        policy=config.policy, track=config.track, seeds=config.seeds, seed=config.seed, temperature=config.temperature
    )
    # the policy (files, observation kind and length on this track) and --out are checked
    # before anything is written
    _, _, meta = table2.check_policy(config.policy, config.track)
    train = meta.get("train_config") if isinstance(meta.get("train_config"), dict) else {}
    trained = train.get("track", "s")
    trained_on = f"{train.get('train_tracks')} generated tracks" if trained == "random" else f"'{trained}'"
    out = common.check_out_dir(out)
    common.write_config(out, dataclasses.asdict(config))
    row, episodes = table2.run_adaptive(t2, config.track, progress)
    payload = {
        "config": provenance.portable_paths(dataclasses.asdict(config)),
        "summary": {k: v for k, v in row.items() if k != "per_seed"},
        "per_seed": row["per_seed"],
        "analysis": analyse(episodes, config.near_m),
        "steps": [
            {
                "T": e["T"].tolist(),
                "sigma_max": [round(float(s), 5) for s in e["sigma_max"]],
                "obstacle_distance_m": [round(float(d), 4) for d in e["obstacle_distance"]],
                "curvature": [float(c) for c in e["curvature"]],
                "reward": [round(float(r), 5) for r in e["rewards"]],
                "xy": np.round(e["poses"][1:, :2], 4).tolist(),
            }
            for e in episodes
        ],
    }
    if config.oracle:
        along = compute_map.oracle_along(config.policy, config.track, config.seed, temperature=config.temperature)
        payload["oracle"] = {
            "agreement": along["agreement"],
            "T": along["oracle_T"].tolist(),
            "sigma_max": along["oracle_sigma_max"].tolist(),
        }
        compute_map.plot_compute_map(
            along,
            out / "where_compute_goes.png",
            f"{row['method']} and the oracle on '{config.track}', seed {config.seed}",
        )
    io.write_json(out / "generalization.json", payload)
    adaptive_run.plot_choices(
        track_files.resolve_track(config.track),
        episodes[0],
        out / "generalization.png",
        f"{row['method']} (trained on {trained_on}) on unseen '{config.track}'",
    )
    return payload


def format_summary(payload: dict) -> str:
    """Human-readable summary of the claim's numbers (what the command prints)."""
    a = payload["analysis"]

    def f(x):
        return "n/a" if x is None else f"{x:+.3f}"

    def split(d, digits=2):
        ins = "n/a" if d["inside"] is None else f"{d['inside']:.{digits}f}"
        outs = "n/a" if d["outside"] is None else f"{d['outside']:.{digits}f}"
        return f"{ins} vs {outs} ({d['n_inside']} steps inside)"

    s = payload["summary"]
    rew = s["episode_reward"]
    return "\n".join(
        [
            f"{s['method']} on '{payload['config']['track']}': reward {rew['mean']:.2f} ± {rew['std']:.2f}, "
            f"collisions {s['collisions']}, reached goal {s['reached_goal']}/{rew['n']}",
            f"  corr(T, obstacle proximity) = {f(a['corr_T_vs_obstacle_proximity'])}, "
            f"corr(sigma_max, obstacle proximity) = {f(a['corr_sigma_vs_obstacle_proximity'])}",
            f"  corr(T, |curvature|) = {f(a['corr_T_vs_abs_curvature'])}, "
            f"corr(sigma_max, |curvature|) = {f(a['corr_sigma_vs_abs_curvature'])}",
            f"  mean T near obstacle vs elsewhere: {split(a['T_near_obstacle_vs_elsewhere'])}",
            f"  mean sigma_max near obstacle vs elsewhere: {split(a['sigma_near_obstacle_vs_elsewhere'])}",
            f"  mean T on curves vs straights: {split(a['T_on_curves_vs_straights'])}",
        ]
    )


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd generalize`` (``--policy``, ``--track``, ``--seeds``, ``--temperature``, ``--oracle``,
    ``--quiet``, ``--out``) through :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="the ALP policy on a track it never saw (oval by default)",
        description="Run a trained ALP policy (the shipped one, trained on generated tracks, by default) on a track "
        "it was not trained on; "
        "writes the episodes' summary, a figure and config.json to --out.",
        outputs=(("results", ("generalization.json",)), ("figure", ("generalization.png",))),
    )
