"""One point of ``alpmbd sweep``: what a ``--policies`` entry is, a point's evaluation (on the vehicle's track set,
or on a registered task's random starts through :mod:`alpmbd.evaluation.task_evaluation`), its file, its
``sweep.json`` row and the re-measurement of its latency.

Finished points live in one book (:mod:`alpmbd.records`), ``points.jsonl`` under ``--out``, one record
per point; a folder written before the book, with ``points/<name>.json``, is read too."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax

from alpmbd import io, mpc, provenance, records, validation
from alpmbd.adaptive import policy_io
from alpmbd.evaluation import task_evaluation
from alpmbd.experiments import evaluate
from alpmbd.tasks import registry, vehicle
from alpmbd.tasks.vehicle import track_files


def policy_entry(config, folder: str, index: int) -> dict:
    """What ``--policies`` entry ``folder`` is: an evaluate output (read now) or a policy folder (loaded now).

    On a non-vehicle ``config.task`` a candidate is an evaluation on the sweep's episodes (the same task
    options, episodes, seed, ``N``, ``H`` and temperature), or a policy folder trained on it, whose recorded
    task options give the sweep's task."""
    path = Path(folder)
    if config.task != registry.VEHICLE and not policy_io.is_policy_source(folder):
        if not records.has_run(folder, ("summary", "config")):
            raise validation.InputError(
                f"--policies entry {path} is neither a policy folder (policy.json) nor an alpmbd evaluate folder "
                f"(summary.json) or a packed one (BOOK.jsonl#NAME) on task {config.task!r}."
            )
    elif config.task != registry.VEHICLE:
        scheduler = task_evaluation.load_task_policy(folder, config.task, config.num_samples, config.temperature)
        given, recorded = dict(config.task_options), scheduler.meta.get("task_options") or {}
        task_evaluation.build_task(config.task, given, scheduler)  # the policy reads the task's observation
        if registry.task_options(config.task, recorded | given) != registry.task_options(config.task, given):
            raise validation.InputError(
                f"the policy in {path} records the task options {recorded}, which change the sweep's task; give "
                "them with --task-option so that every point runs the same task."
            )
        return {
            "kind": "policy",
            "path": scheduler.path,
            "scheduler": scheduler,
            "name": f"alp{index}-{records.run_name(folder)}",
        }
    if records.has_run(folder, ("summary", "config")):
        summary = evaluate.read_evaluation(folder, dataclasses.asdict(config), "the sweep")
        summary["summary"].setdefault("mean_ms_per_step", None)  # a task's evaluation times no step
        return {
            "kind": "evaluated",
            "path": provenance.portable_ref(folder),
            "payload": summary,
            "name": f"alp{index}-{records.run_name(folder)}",
        }
    if (path / "policy.json").is_file():
        scheduler = evaluate.policy_scheduler(path, config.num_samples, config.temperature)
        return {
            "kind": "policy",
            "path": provenance.portable_path(path),
            "scheduler": scheduler,
            "name": f"alp{index}-{path.name}",
        }
    raise validation.InputError(
        f"--policies entry {path} is neither an alpmbd evaluate folder (summary.json), a packed one "
        "(BOOK.jsonl#NAME) nor a policy folder (policy.json)."
    )


POINTS_BOOK = "points.jsonl"
"""The book of a sweep's finished points, one record per point, under ``--out``."""


def _point_of(payload: object, name: str) -> dict | None:
    return payload if isinstance(payload, dict) and payload.get("name") == name and "summary" in payload else None


def read_point(out: Path, name: str) -> dict | None:
    """A finished point's payload, or None when it is missing or not one (then it is redone).

    Read from the folder's book, else from the per-point file ``points/<name>.json`` of a
    folder written before the book.
    """
    found = _point_of(records.read_book(Path(out) / POINTS_BOOK).get(name), name)
    if found is not None:
        return found
    path = Path(out) / "points" / f"{name}.json"
    if not path.is_file():
        return None
    try:
        return _point_of(io.read_json(path), name)
    except (OSError, ValueError):
        return None


def write_point(out: Path, payload: dict) -> None:
    """Put a finished point into the folder's book (atomically, at once)."""
    records.put_record(Path(out) / POINTS_BOOK, payload["name"], payload)


def evaluate_point(config, name: str, scheduler, track_list, groups, revision: dict) -> dict:
    """A vehicle point: every ``(track, seed)`` episode of the sweep (:func:`~alpmbd.experiments.evaluate.
    evaluate_episodes`), its summary, the code revision and the episodes."""
    result = evaluate.evaluate_episodes(
        track_list,
        scheduler,
        groups=groups,
        seeds=config.seeds,
        seed=config.seed,
        horizon=config.horizon,
        batch=config.batch,
        latency_calls=config.latency_calls,
    )
    payload = evaluate.summary_payload(scheduler, result)
    return {"name": name, **payload, "code_revision": revision, "episodes": result["episodes"]}


def evaluate_task_point(config, task, name: str, scheduler, revision: dict) -> dict:
    """A point on a registered non-vehicle ``task``: ``config.episodes`` random starts, as ``alpmbd evaluate
    --task`` runs them (:func:`~alpmbd.evaluation.task_evaluation.evaluate_task`). No latency is measured
    (``mean_ms_per_step`` None: the point is on the ``T`` front only)."""
    result = task_evaluation.evaluate_task(
        task, scheduler, config.episodes, config.seed, config.horizon, config.batch, progress=False
    )
    payload = task_evaluation.summary_payload(config.task, scheduler, result)
    payload["summary"] |= {"mean_ms_per_step": None}
    return {
        "name": name,
        **payload,
        "latency_ms": {},
        "groups": {},
        "code_revision": revision,
        "episodes": result["episodes"],
    }


def point_row(payload: dict, kind: str) -> dict:
    """``sweep.json``'s entry of a point: its identity, summary and latency table (no per-episode records)."""
    s = payload["scheduler"]
    return {
        "name": payload["name"],
        "kind": kind,
        "method": payload["method"],
        "scheduler": s,
        "summary": payload["summary"],
        "groups": payload.get("groups", {}),
        "latency_ms": payload.get("latency_ms", {}),
        "wall_s": payload["wall_s"],
    }


def retime(config, out: Path, points, schedulers, track_list, progress: bool) -> None:
    """Re-measure every finished vehicle grid point's latency; rewrite its ``ms_per_step`` (episodes and summary)."""
    from tqdm import tqdm

    stacked = track_files.stack_tracks(track_list)  # the padding evaluate_episodes timed with
    first = jax.tree_util.tree_map(lambda x: x[0], stacked)
    task = vehicle.make_task(track_list[0])
    for point, scheduler in tqdm(
        list(zip(points, schedulers, strict=True)), desc="retime", disable=not progress, unit="point"
    ):
        payload = read_point(out, point.name)
        if payload is None:
            continue
        mpc_config = mpc.MPCConfig(horizon=config.horizon, sampler=scheduler.method.config)
        table = evaluate.fixed_latency(task, scheduler, mpc_config, first, config.latency_calls, config.seed)
        ms = table[scheduler.T]["median_ms"]
        for episode in payload["episodes"]:
            episode["ms_per_step"] = ms
        payload["latency_ms"] = {str(T): row for T, row in table.items()}
        payload["summary"]["mean_ms_per_step"] = ms
        for group in payload.get("groups", {}).values():
            group["mean_ms_per_step"] = ms
        payload["retimed"] = time.strftime("%Y-%m-%dT%H:%M:%S")
        write_point(out, payload)
