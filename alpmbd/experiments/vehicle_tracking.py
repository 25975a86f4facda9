"""Vehicle trajectory tracking with a fixed-schedule method (paper Table II rows, Figs. ALP-MBD).

Each seed drives one episode on the per-step (real-time) path, :class:`alpmbd.mpc.Controller`,
timing every control step after compile. Writes ``vehicle.json`` (per-seed results and a
summary), ``vehicle.png`` (track, obstacle, driven trajectories, start and goal),
``vehicle.gif`` (an animation of seed 0) and ``config.json`` into the output folder.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import methods, mpc, validation
from alpmbd.tasks import tracks as tracks_lib
from alpmbd.tasks import vehicle


@dataclasses.dataclass(frozen=True)
class VehicleRunConfig:
    """One fixed-schedule vehicle experiment.

    Attributes:
      method: ``vp``, ``lp``, ``mppi`` or ``cem``.
      track: ``s``, ``oval`` or ``eight``.
      T: noise levels per solve (iterations = ``T - 1``), >= 2.
      sigma_max: LP-MBD's top std.
      beta0, beta1: VP-MBD's schedule.
      sigma: constant std of MPPI and CEM.
      seeds: episodes, >= 1.
      num_samples: ``N``.
      horizon: ``H``.
      temperature: weighting temperature (normalized softmax).
      seed: base PRNG seed; episode ``i`` uses ``key(seed + i)``.
    """

    method: str = "lp"
    track: str = "s"
    T: int = 17
    sigma_max: float = 1.8
    beta0: float = 1e-4
    beta1: float = 1e-2
    sigma: float = methods.DEFAULT_BASELINE_SIGMA
    seeds: int = 5
    num_samples: int = 100
    horizon: int = 50
    temperature: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        validation.check_choice("method", self.method, methods.METHODS)
        validation.check_choice("track", self.track, tuple(tracks_lib.TRACKS))
        validation.check_int_at_least("T", self.T, 2)
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("H (horizon)", self.horizon, 1)

    def make_method(self) -> methods.Method:
        """The sampler method this config names."""
        common = dict(num_samples=self.num_samples, temperature=self.temperature)
        if self.method == "vp":
            return methods.vp_mbd(self.beta0, self.beta1, **common)
        if self.method == "lp":
            return methods.lp_mbd(self.sigma_max, **common)
        return methods.make_method(self.method, sigma=self.sigma, **common)


def drive(
    task: vehicle.VehicleTask, controller: mpc.Controller, method: methods.Method, T: int, key: jax.Array, progress=None
) -> dict:
    """One episode on the per-step path; returns per-step arrays and timings."""
    step = jax.jit(task.step)
    state = task.reset()
    plan = controller.initial_plan()
    poses, rewards, d_lat, collisions, latencies = [np.asarray(state.pose)], [], [], [], []
    for t in range(task.max_steps):
        step_key = jax.random.fold_in(key, t)  # made before the clock starts, as a real-time loop would
        start = time.perf_counter()
        u, plan, _ = controller(step_key, state, plan, T, method.schedule)
        jax.block_until_ready(u)
        latencies.append((time.perf_counter() - start) * 1e3)
        state, metrics = step(state, u)
        poses.append(np.asarray(state.pose))
        rewards.append(float(metrics.reward))
        d_lat.append(float(metrics.d_lat))
        collisions.append(bool(metrics.collision))
        if progress is not None:
            progress.update(1)
        if bool(state.done):
            break
    return {
        "poses": np.asarray(poses),
        "rewards": np.asarray(rewards),
        "d_lat": np.asarray(d_lat),
        "collisions": np.asarray(collisions),
        "latency_ms": np.asarray(latencies),
        "reached_goal": bool(state.reached_goal),
        "nonfinite": bool(state.nonfinite),
        "steps": int(state.t),
    }


def summarize(episode: dict) -> dict:
    """Per-seed record; a non-finite episode reports ``null`` scores, never a number."""
    valid = not episode["nonfinite"] and bool(np.all(np.isfinite(episode["rewards"])))
    lat = episode["latency_ms"][1:] if len(episode["latency_ms"]) > 1 else episode["latency_ms"]
    return {
        "episode_reward": float(episode["rewards"].sum()) if valid else None,
        "collisions": int(episode["collisions"].sum()),
        "mean_lateral_error": float(np.abs(episode["d_lat"]).mean()) if valid else None,
        "reached_goal": episode["reached_goal"],
        "steps_to_goal": episode["steps"] if episode["reached_goal"] else None,
        "steps": episode["steps"],
        "nonfinite": episode["nonfinite"],
        "latency_median_ms": float(np.median(lat)),
        "latency_p95_ms": float(np.percentile(lat, 95)),
    }


def _mean_std(values: list) -> dict:
    vals = [v for v in values if v is not None]
    if not vals:
        return {"mean": None, "std": None, "n": 0}
    return {"mean": float(np.mean(vals)), "std": float(np.std(vals)), "n": len(vals)}


def run(config: VehicleRunConfig, progress: bool = True) -> tuple[dict, list[dict]]:
    """Run every seed; returns the JSON payload and the raw episodes."""
    from tqdm import tqdm

    task = vehicle.make_task(config.track)
    method = config.make_method()
    controller = mpc.Controller(task, mpc.MPCConfig(horizon=config.horizon, sampler=method.config))
    episodes = []
    with tqdm(
        total=config.seeds * task.max_steps,
        desc=f"{config.method} on {config.track}",
        disable=not progress,
        unit="step",
    ) as bar:
        for i in range(config.seeds):
            episodes.append(drive(task, controller, method, config.T, jax.random.key(config.seed + i), bar))
    per_seed = [summarize(e) for e in episodes]
    payload = {
        "method": config.method,
        "track": config.track,
        "T": config.T,
        "sigma_max": float(mpc.top_std(method.schedule, jnp.int32(config.T))),
        "config": dataclasses.asdict(config),
        "task": dataclasses.asdict(task.params) | {"track_length_m": task.track.length, "max_steps": task.max_steps},
        "per_seed": per_seed,
        "summary": {
            "episode_reward": _mean_std([r["episode_reward"] for r in per_seed]),
            "collisions": _mean_std([r["collisions"] for r in per_seed]),
            "mean_lateral_error": _mean_std([r["mean_lateral_error"] for r in per_seed]),
            "steps_to_goal": _mean_std([r["steps_to_goal"] for r in per_seed]),
            "reached_goal": sum(r["reached_goal"] for r in per_seed),
            "nonfinite_episodes": sum(r["nonfinite"] for r in per_seed),
            "latency_median_ms": float(np.median(np.concatenate([e["latency_ms"][1:] for e in episodes]))),
            "latency_p95_ms": float(np.percentile(np.concatenate([e["latency_ms"][1:] for e in episodes]), 95)),
        },
        "compiles": controller.trace_count,
    }
    return payload, episodes


def _draw_track(ax, track: tracks_lib.Track) -> None:
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Affine2D

    pts = track.sample_points(0.1)
    ax.plot(pts[:, 0], pts[:, 1], "k-", lw=1.2, label="reference")
    for o in track.obstacles:
        rect = Rectangle((-o.half_length, -o.half_width), 2 * o.half_length, 2 * o.half_width, color="0.6")
        rect.set_transform(Affine2D().rotate(o.yaw).translate(o.cx, o.cy) + ax.transData)
        ax.add_patch(rect)
    gx, gy, _ = track.goal()
    ax.plot(*track.start[:2], "o", color="tab:red", ms=8, label="start")
    ax.plot(gx, gy, "o", color="tab:green", ms=8, label="goal")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot(payload: dict, episodes: list[dict], path: Path) -> None:
    """Track, obstacle, every seed's driven trajectory, start and goal points."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    track = tracks_lib.TRACKS[payload["track"]]
    fig, ax = plt.subplots(figsize=(7, 6))
    _draw_track(ax, track)
    for i, e in enumerate(episodes):
        ax.plot(e["poses"][:, 0], e["poses"][:, 1], lw=1, alpha=0.8, label=f"seed {i}")
    s = payload["summary"]["episode_reward"]
    reward = "n/a" if s["mean"] is None else f"{s['mean']:.1f} +- {s['std']:.1f}"
    ax.set_title(f"{payload['method'].upper()} on {payload['track']}: T={payload['T']}, reward {reward}")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def animate(payload: dict, episode: dict, path: Path, every: int = 3) -> None:
    """GIF of one episode: the vehicle's footprint moving along its trajectory."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Affine2D

    track = tracks_lib.TRACKS[payload["track"]]
    params = payload["task"]
    fig, ax = plt.subplots(figsize=(5, 4.5))
    _draw_track(ax, track)
    (trail,) = ax.plot([], [], "-", color="tab:blue", lw=1.2)
    body = Rectangle((-params["length"] / 2, -params["width"] / 2), params["length"], params["width"], color="tab:blue")
    ax.add_patch(body)
    poses = episode["poses"]
    frames = list(range(0, len(poses), every)) + [len(poses) - 1]

    def update(k):
        x, y, th, _ = poses[k]
        trail.set_data(poses[: k + 1, 0], poses[: k + 1, 1])
        body.set_transform(Affine2D().rotate(th).translate(x, y) + ax.transData)
        ax.set_title(f"{payload['method'].upper()} on {payload['track']}: step {k}", fontsize=9)
        return trail, body

    anim = FuncAnimation(fig, update, frames=frames, blit=False)
    anim.save(path, writer=PillowWriter(fps=15), dpi=60)
    plt.close(fig)


def main(config: VehicleRunConfig, out: Path, progress: bool = True) -> dict:
    """Run, then write ``vehicle.json``, ``vehicle.png``, ``vehicle.gif`` and ``config.json``."""
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps(dataclasses.asdict(config), indent=2))
    payload, episodes = run(config, progress)
    (out / "vehicle.json").write_text(json.dumps(payload, indent=2, allow_nan=False))
    plot(payload, episodes, out / "vehicle.png")
    animate(payload, episodes[0], out / "vehicle.gif")
    return payload


def format_summary(payload: dict) -> str:
    """A short human-readable table of the per-seed results."""
    lines = [
        f"{payload['method'].upper()} on track '{payload['track']}', T={payload['T']}, "
        f"top std={payload['sigma_max']:.3g}",
        f"{'seed':>4} {'reward':>10} {'collisions':>10} {'mean |d_lat|':>12} {'steps to goal':>13} {'median ms':>9} "
        f"{'p95 ms':>7}",
    ]
    for i, r in enumerate(payload["per_seed"]):
        reward = "non-finite" if r["episode_reward"] is None else f"{r['episode_reward']:.2f}"
        lat = "-" if r["mean_lateral_error"] is None else f"{r['mean_lateral_error']:.3f}"
        goal = "-" if r["steps_to_goal"] is None else str(r["steps_to_goal"])
        lines.append(
            f"{i:>4} {reward:>10} {r['collisions']:>10} {lat:>12} {goal:>13} {r['latency_median_ms']:>9.2f} "
            f"{r['latency_p95_ms']:>7.2f}"
        )
    s = payload["summary"]
    if s["episode_reward"]["mean"] is not None:
        lines.append(
            f"mean reward {s['episode_reward']['mean']:.2f} +- {s['episode_reward']['std']:.2f} over "
            f"{s['episode_reward']['n']} seeds; latency median {s['latency_median_ms']:.2f} ms, "
            f"p95 {s['latency_p95_ms']:.2f} ms"
        )
    return "\n".join(lines)
