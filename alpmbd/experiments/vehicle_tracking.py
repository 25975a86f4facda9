"""Vehicle trajectory tracking with a fixed-schedule method (paper Table II rows, Figs. ALP-MBD).

``alpmbd vehicle``: each seed drives one episode on the per-step (real-time) path,
:class:`alpmbd.mpc.Controller`, timing every control step after compile
(:func:`alpmbd.experiments.common.drive`). Writes ``vehicle.json`` (per-seed results and
a summary), ``vehicle.png`` (track, obstacle, driven trajectories, start and goal),
``vehicle.gif`` (an animation of seed 0) and ``config.json`` into the output folder.
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from alpmbd import io, methods, mpc, schedules, validation
from alpmbd.experiments import command, common, method_args
from alpmbd.experiments.config_args import config_kwargs, option
from alpmbd.tasks import registry, vehicle
from alpmbd.tasks.vehicle import track_files
from alpmbd.tasks.vehicle import tracks as tracks_lib

T_LIMIT = 2**31 - 1
"""Largest ``T`` (the sampler carries it as an int32)."""


PARAM_FIELDS = ("sigma_max", "beta0", "beta1", "sigma")
"""Method parameters :class:`VehicleRunConfig` keeps as fields of their own (as its ``config.json`` records them);
every other one is in ``params``."""


@dataclasses.dataclass(frozen=True)
class VehicleRunConfig:
    """One fixed-schedule vehicle experiment (the fields declared with
    :func:`~alpmbd.experiments.config_args.option` are ``alpmbd vehicle``'s options).

    Attributes:
      method: a registered method (:func:`alpmbd.methods.method_names`: ``vp``, ``lp``,
        ``mppi``, ``cem``).
      track: ``s``, ``oval`` or ``eight``.
      T: noise levels per solve (iterations = ``T - 1``), in ``[2, 2**31 - 1]``.
      sigma_max: LP-MBD's top std.
      beta0, beta1: VP-MBD's schedule.
      sigma: constant std of MPPI and CEM.
      params: the method's other parameters, ``(name, value)`` pairs or a mapping (e.g. CEM's
        ``elite_fraction`` or a parameter of a method registered outside); each must be one of the method's.
      seeds: episodes, >= 1.
      num_samples: ``N``.
      horizon: ``H``.
      temperature: weighting temperature (normalized softmax).
      seed: base PRNG seed; episode ``i`` uses ``key(seed + i)``.
      imports: modules or ``.py`` files imported first (where outside methods register themselves).
    """

    method: str = option("lp", "fixed-schedule method", choices=methods.method_names)
    track: str = option("s", "s, oval, eight, gen-<seed> or FILE.json")
    T: int = option(17, "noise levels per solve, >= 2")
    sigma_max: float = schedules.DEFAULT_SIGMA_MAX
    beta0: float = schedules.DEFAULT_BETA0
    beta1: float = schedules.DEFAULT_BETA1
    sigma: float = methods.DEFAULT_BASELINE_SIGMA
    seeds: int = option(5, "episodes, >= 1")
    num_samples: int = option(100, "samples per level N >= 1", flag="--samples")
    horizon: int = option(50, "planning horizon H >= 1")
    temperature: float = vehicle.TEMPERATURE
    seed: int = 0
    params: tuple[tuple[str, float], ...] = ()
    imports: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "imports", tuple(str(m) for m in self.imports))
        for target in self.imports:
            registry.import_plugin(target)
        object.__setattr__(self, "params", method_args.normalize_pairs(self.params, PARAM_FIELDS))
        validation.check_choice("method", self.method, methods.method_names())
        method_args.check_params(dict(self.params), [self.method])
        track_files.resolve_track(self.track)  # a registered name, gen-<seed> or a .json file
        validation.check_int_at_least("T", self.T, 2)
        if self.T > T_LIMIT:
            raise validation.InputError(f"T must be an integer in [2, {T_LIMIT}] (int32), got {self.T}.")
        validation.check_int_at_least("seeds", self.seeds, 1)
        validation.check_int_at_least("H (horizon)", self.horizon, 1)

    def make_method(self) -> methods.Method:
        """The sampler method this config names, built through the method registry."""
        spec = methods.get_spec(self.method)
        params = spec.pick_params({name: getattr(self, name) for name in PARAM_FIELDS} | dict(self.params))
        return spec.build(params, num_samples=self.num_samples, temperature=self.temperature)


COMMAND = "vehicle"
"""The ``alpmbd`` subcommand this module registers."""
Config = VehicleRunConfig


def vehicle_record(before: vehicle.VehicleState, after: vehicle.VehicleState, metrics, info) -> dict:
    """What a vehicle episode keeps of each step: pose after it, reward, lateral error, collision."""
    return {
        "poses": np.asarray(after.pose),
        "rewards": float(metrics.reward),
        "d_lat": float(metrics.d_lat),
        "collisions": bool(metrics.collision),
    }


def finish_episode(task: vehicle.VehicleTask, arrays: dict, final: vehicle.VehicleState) -> dict:
    """The episode record: the per-step arrays, ``poses`` with the start pose first, and the outcome."""
    start = np.asarray(task.reset().pose)[None]
    return arrays | {
        "poses": np.concatenate([start, arrays["poses"]]),
        "reached_goal": bool(final.reached_goal),
        "nonfinite": bool(final.nonfinite),
        "steps": int(final.t),
    }


def drive(
    task: vehicle.VehicleTask, controller: mpc.Controller, method: methods.Method, T: int, key: jax.Array, progress=None
) -> dict:
    """One episode of ``method`` at ``T`` on the per-step path; returns per-step arrays and timings."""

    def control(k, state, plan):
        return controller(k, state, plan, T, method.schedule)

    arrays, final = common.drive(
        task, control, key, task.max_steps, vehicle_record, plan=controller.initial_plan(), progress=progress
    )
    return finish_episode(task, arrays, final)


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


def compute(config: VehicleRunConfig, progress: bool = True) -> tuple[dict, list[dict]]:
    """Run every seed (writes nothing); returns the JSON payload and the raw episodes."""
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
    latencies = np.concatenate([e["latency_ms"][1:] for e in episodes])
    payload = {
        "method": config.method,
        "track": config.track,
        "T": config.T,
        "sigma_max": float(mpc.top_std(method.schedule, jnp.int32(config.T))),
        "config": dataclasses.asdict(config),
        "task": dataclasses.asdict(task.params) | {"track_length_m": task.track.length, "max_steps": task.max_steps},
        "per_seed": per_seed,
        "summary": {
            "episode_reward": common.mean_std([r["episode_reward"] for r in per_seed]),
            "collisions": common.mean_std([r["collisions"] for r in per_seed]),
            "mean_lateral_error": common.mean_std([r["mean_lateral_error"] for r in per_seed]),
            "steps_to_goal": common.mean_std([r["steps_to_goal"] for r in per_seed]),
            "reached_goal": sum(r["reached_goal"] for r in per_seed),
            "nonfinite_episodes": sum(r["nonfinite"] for r in per_seed),
            "latency_median_ms": float(np.median(latencies)),
            "latency_p95_ms": float(np.percentile(latencies, 95)),
        },
        "compiles": controller.trace_count,
    }
    return payload, episodes


def draw_track(ax, track: tracks_lib.Track) -> None:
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
    plt = common.pyplot()
    track = track_files.resolve_track(payload["track"])
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_track(ax, track)
    for i, e in enumerate(episodes):
        ax.plot(e["poses"][:, 0], e["poses"][:, 1], lw=1, alpha=0.8, label=f"seed {i}")
    s = payload["summary"]["episode_reward"]
    reward = "n/a" if s["mean"] is None else f"{s['mean']:.1f} +- {s['std']:.1f}"
    ax.set_title(f"{payload['method'].upper()} on {payload['track']}: T={payload['T']}, reward {reward}")
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    common.save_figure(fig, path)


def animate(payload: dict, episode: dict, path: Path, every: int = 3) -> None:
    """GIF of one episode: the vehicle's footprint moving along its trajectory."""
    plt = common.pyplot()
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Affine2D

    track = track_files.resolve_track(payload["track"])
    params = payload["task"]
    fig, ax = plt.subplots(figsize=(5, 4.5))
    draw_track(ax, track)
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
    with tempfile.TemporaryDirectory() as tmp:  # Pillow writes to a path: render beside, then write atomically
        scratch = Path(tmp) / "animation.gif"
        anim.save(scratch, writer=PillowWriter(fps=15), dpi=60)
        io.write_bytes(path, scratch.read_bytes())
    plt.close(fig)


def run(config: VehicleRunConfig, out: Path, progress: bool = True) -> dict:
    """Run every seed, then write ``vehicle.json``, ``vehicle.png``, ``vehicle.gif`` and ``config.json``."""
    method = config.make_method()  # checks the schedule parameters before anything is written
    schedules.check_float32(method.schedule, config.T)  # and that its stds are finite at this T
    out = common.check_out_dir(out)
    common.write_config(out, dataclasses.asdict(config))
    payload, episodes = compute(config, progress)
    io.write_json(out / "vehicle.json", payload)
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


def _config(args: argparse.Namespace) -> VehicleRunConfig:
    """The config of the options, the method parameters' flags and ``--import``."""
    given = method_args.given_params(args)
    method_args.check_params(given, [args.method])
    fields, params = method_args.split_params(given, PARAM_FIELDS)
    return VehicleRunConfig(
        **config_kwargs(VehicleRunConfig, args),
        **fields,
        params=params,
        imports=tuple(args.imports or ()),
    )


def _arguments(p: argparse.ArgumentParser) -> None:
    method_args.add_method_args(p)
    common.add_import_arg(p, "outside methods call register_method")


def add_subcommand(subparsers) -> None:
    """Register ``alpmbd vehicle`` (method, track, the method parameters' flags of
    :func:`alpmbd.experiments.method_args.add_method_args`, seeds, sizes, ``--import``, ``--quiet``, ``--out``)
    through :func:`alpmbd.experiments.command.add_command`."""
    command.add_command(
        subparsers,
        __name__,
        help="receding-horizon vehicle tracking with a fixed-schedule method",
        description="Run receding-horizon vehicle tracking with one fixed-schedule method over several seeds; "
        "writes vehicle.json, vehicle.png, vehicle.gif and config.json to --out.",
        outputs=(("results", ("vehicle.json",)), ("figure", ("vehicle.png",)), ("animation", ("vehicle.gif",))),
        arguments=_arguments,
        make_config=_config,
    )
