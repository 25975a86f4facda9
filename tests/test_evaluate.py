"""``alpmbd evaluate`` and ``alpmbd sweep``: batched episodes equal to single ones, the policy path,
measured latency, bad input (one sentence, exit 2, no folder), the sweep's resume and figure.

Tiny sizes throughout (N = 8, H = 8, two short JSON tracks), so every test runs in seconds
on a CPU; the batched evaluation compiles once per module (its functions are cached).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import cli, io, mpc, records, schedules, validation
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.policy_io import save_policy
from alpmbd.adaptive.spaces import ALPSpace
from alpmbd.experiments import evaluate, sweep
from alpmbd.tasks import vehicle
from alpmbd.tasks.vehicle import seed_sets, tracks
from alpmbd.tasks.vehicle.track_files import save_track

SIZES = {"num_samples": 8, "horizon": 8}
CLI_SIZES = ["--samples", "8", "--horizon", "8", "--quiet"]
FIELDS = {
    "track",
    "track_index",
    "group",
    "seed",
    "reward",
    "collision_steps",
    "reached_goal",
    "steps",
    "nonfinite",
    "mean_T",
    "mean_sigma_max",
    "ms_per_step",
    "guard_fire_rate",
    "fallback_rate",
}

ROAD = tracks.Track(
    name="road",
    start=(0.0, 0.0, 0.0),
    segments=((6.0, 0.0),),
    obstacles=(tracks.Obstacle(3.0, 1.6, 0.4, 0.3, 0.0), tracks.Obstacle(5.0, -1.8, 0.3, 0.3, 0.0)),
)
"""A short straight, two small obstacles beside the path."""
BLOCKED = tracks.Track(
    name="blocked",
    start=(0.0, 0.0, 0.0),
    segments=((4.0, 0.0), (4.0, 0.1)),
    obstacles=(tracks.Obstacle(2.2, 0.0, 1.0, 10.0, 0.0),),
)
"""An obstacle across the whole road 1.2 m ahead of the start: braking from 3 m/s needs 1.5 m, so it is hit."""


@pytest.fixture(scope="module")
def track_files(tmp_path_factory) -> str:
    """``--tracks`` of the two JSON track files."""
    folder = tmp_path_factory.mktemp("tracks")
    return ",".join(str(save_track(t, folder / f"{t.name}.json")) for t in (ROAD, BLOCKED))


@pytest.fixture(scope="module")
def pair(track_files):
    """LP (T = 3) on both tracks, 2 seeds each, batches of 3 (the second batch padded)."""
    track_list, groups = evaluate.resolve_tracks(track_files)
    scheduler = evaluate.fixed_scheduler("lp", 3, {"sigma_max": 1.0}, num_samples=8)
    result = evaluate.evaluate_episodes(track_list, scheduler, groups=groups, seeds=2, seed=5, horizon=8, batch=3)
    return track_list, scheduler, result


def test_track_groups_resolve_to_the_named_generated_tracks():
    track_list, groups = evaluate.resolve_tracks("val,gen-10003,s")
    assert [t.name for t in track_list] == [f"gen-{s}" for s in seed_sets.VALIDATION_SEEDS] + ["gen-10003", "s"]
    assert groups == ("val",) * 50 + ("gen-10003", "s")
    assert track_list[50] == seed_sets.track_from_seed(10_003)


@pytest.fixture(scope="module")
def policy_dir(tmp_path_factory) -> Path:
    """A tiny untrained ALP policy (T in 2..4) saved with a paper-observation training config."""
    folder = tmp_path_factory.mktemp("policy") / "alp-tiny"
    task = vehicle.make_task(ROAD)
    policy = SchedulerPolicy(ALPSpace(T_min=2, T_max=4), PolicyConfig.for_task(task, hidden=(8,)))
    save_policy(folder, policy, policy.init(jax.random.key(0)), {"seed": 7, "train_config": {"observation": "paper"}})
    return folder


def test_batched_records_equal_each_episode_run_alone(pair):
    track_list, scheduler, result = pair
    records = result["episodes"]
    assert [(r["track"], r["seed"]) for r in records] == [("road", 5), ("road", 6), ("blocked", 5), ("blocked", 6)]
    assert result["batch"] == 3 and result["num_steps"] == max(vehicle.make_task(t).max_steps for t in track_list)
    config = mpc.MPCConfig(horizon=8, sampler=scheduler.method.config)
    for index, track in enumerate(track_list):
        task = vehicle.make_task(track)  # its own padding and step limit

        @jax.jit
        def alone(key, task=task):
            return mpc.run_episode(task, config, key, task.reset(), task.max_steps, 3, scheduler.method.schedule)

        for r in (r for r in records if r["track_index"] == index):
            e = alone(jax.random.fold_in(jax.random.key(r["seed"]), index))
            valid = np.asarray(e.valid)
            assert r["steps"] == int(valid.sum())
            assert r["reward"] == pytest.approx(float(jnp.sum(jnp.where(e.valid, e.metrics.reward, 0.0))), rel=1e-6)
            assert r["collision_steps"] == int(np.sum(np.asarray(e.metrics.collision) & valid))
            assert r["reached_goal"] == bool(e.states.reached_goal[-1]) and not r["nonfinite"]
            assert r["mean_T"] == 3.0 and r["mean_sigma_max"] == pytest.approx(1.0)
    latency = result["latency_ms"]
    assert list(latency) == ["3"] and latency["3"]["calls"] >= 20 and latency["3"]["median_ms"] > 0
    assert all(r["ms_per_step"] == latency["3"]["median_ms"] for r in records)


def test_a_road_blocked_across_its_width_runs_and_reports_collisions(pair):
    _, scheduler, result = pair
    blocked = [r for r in result["episodes"] if r["track"] == "blocked"]
    assert blocked and all(r["collision_steps"] > 0 and r["reward"] is not None for r in blocked)
    payload = evaluate.summary_payload(scheduler, result)
    assert payload["groups"][next(g for g in payload["groups"] if g.endswith("blocked.json"))]["collision_rate"] == 1.0
    assert payload["summary"]["collision_rate"] >= 0.5 and payload["summary"]["episodes"] == 4
    reward = payload["summary"]["reward"]
    # two seeds per track: a track's episodes are averaged first, the interval is over the 2 tracks
    assert reward["low"] <= reward["mean"] <= reward["high"] and reward["n"] == 2
    assert payload["summary"]["reward_unit"] == "track"
    by_track = [np.mean([r["reward"] for r in result["episodes"] if r["track_index"] == i]) for i in (0, 1)]
    assert reward["mean"] == pytest.approx(np.mean(by_track))
    worst = min(result["episodes"], key=lambda r: r["reward"])
    assert payload["summary"]["worst_reward"] == worst["reward"] == payload["summary"]["tail_mean_reward"]


def test_cli_evaluate_writes_the_records_the_api_gives(track_files, pair, tmp_path, capsys):
    out = tmp_path / "eval"
    argv = ["evaluate", "--method", "lp", "--T", "3", "--sigma-max", "1", "--tracks", track_files]
    assert cli.main([*argv, "--seeds", "2", "--seed", "5", "--batch", "3", *CLI_SIZES, "--out", str(out)]) == 0
    stdout = capsys.readouterr().out.splitlines()
    assert stdout[0].startswith("LP-MBD (T=3, sigma_max=1) on ") and "4 episodes" in stdout[0]
    assert "ms/step (measured)" in stdout[0]
    records = json.loads((out / "episodes.json").read_text())["episodes"]
    assert len(records) == 4 and all(set(r) == FIELDS for r in records)
    mine = [{k: v for k, v in r.items() if k != "ms_per_step"} for r in records]
    api = [{k: v for k, v in r.items() if k != "ms_per_step"} for r in pair[2]["episodes"]]
    assert mine == api  # the same episodes, whichever way they are run
    summary = json.loads((out / "summary.json").read_text())
    described = summary["scheduler"]
    assert described == {
        "kind": "fixed",
        "method": "lp",
        "T": 3,
        "params": {"sigma_max": 1.0},
        "sigma_max": described["sigma_max"],
    }
    assert described["sigma_max"] == pytest.approx(1.0)
    assert set(summary["wall_s"]) == {"compile", "episodes", "latency", "total"} and len(summary["groups"]) == 2
    assert json.loads((out / "config.json").read_text())["tracks"] == track_files


def test_cli_temperature_reaches_the_sampler(track_files, pair, tmp_path):
    out = tmp_path / "hot"
    argv = ["evaluate", "--method", "lp", "--T", "3", "--sigma-max", "1", "--tracks", track_files, "--temperature", "5"]
    assert (
        cli.main([*argv, "--seeds", "2", "--seed", "5", "--batch", "3", *CLI_SIZES, "--quiet", "--out", str(out)]) == 0
    )
    assert json.loads((out / "config.json").read_text())["temperature"] == 5.0
    hot = [r["reward"] for r in json.loads((out / "episodes.json").read_text())["episodes"]]
    cold = [r["reward"] for r in pair[2]["episodes"]]  # the same episodes at the default temperature
    assert len(hot) == len(cold) and all(h != c for h, c in zip(hot, cold, strict=True))


def test_policy_path_chooses_T_in_range_with_a_measured_latency_per_T(track_files, policy_dir, tmp_path):
    config = evaluate.EvaluateConfig(policy=str(policy_dir), tracks=track_files, batch=2, **SIZES)
    payload = evaluate.run(config, tmp_path / "alp", progress=False)
    assert payload["method"] == "ALP-MBD" and payload["scheduler"]["seed"] == 7
    assert payload["scheduler"]["observation"] == "paper"
    records = json.loads((tmp_path / "alp" / "episodes.json").read_text())["episodes"]
    assert len(records) == 2 and all(set(r) == FIELDS for r in records)
    assert all(2.0 <= r["mean_T"] <= 4.0 and r["steps"] > 0 and r["ms_per_step"] > 0 for r in records)
    latency = payload["latency_ms"]
    assert latency and set(latency) <= {"2", "3", "4"}
    assert all(row["source"] == "measured" and row["calls"] >= 20 for row in latency.values())
    assert min(r["median_ms"] for r in latency.values()) <= min(r["ms_per_step"] for r in records)


@pytest.mark.parametrize("guarded", [False, True])
def test_the_policy_path_drives_the_episodes_of_the_per_step_adaptive_controller(policy_dir, guarded):
    from alpmbd.adaptive import AdaptiveController

    guard = mpc.Guard(0.0, 3, schedules.LPSchedule(0.8)) if guarded else None  # fires at every step
    scheduler = evaluate.policy_scheduler(policy_dir, num_samples=8, temperature=0.1, guard=guard)
    result = evaluate.evaluate_episodes([ROAD], scheduler, seeds=1, seed=4, horizon=8)
    (record,) = result["episodes"]
    task = vehicle.make_task(ROAD, observation="paper")
    config = mpc.MPCConfig(horizon=8, sampler=scheduler.sampler)
    ctrl = AdaptiveController(task, config, scheduler.policy, scheduler.params, guard=guard)
    key = jax.random.fold_in(jax.random.key(4), 0)
    state, plan = task.reset(), ctrl.initial_plan()
    total, compute, fired = 0.0, [], []
    while not bool(state.done):
        u, plan, info = ctrl(jax.random.fold_in(key, int(state.t)), state, plan)
        state, metrics = task.step(state, u)
        total += float(metrics.reward)
        compute.append(int(info.T) + int(info.extra_T))
        fired.append(int(info.extra_T) > 0)
    # the same episode: the same steps and compute; the reward to float32 rounding of two compiled programs
    # (the batched one under vmap, the per-step one with the step's XLA options), carried along the trajectory
    assert record["steps"] == len(compute) and record["reward"] == pytest.approx(total, rel=1e-4)
    assert record["mean_T"] == pytest.approx(np.mean(compute)) and record["guard_fire_rate"] == np.mean(fired)
    if guarded:  # every planning reward is below 0: the fallback runs at every step and is counted
        assert record["guard_fire_rate"] == 1.0 and 0 < record["fallback_rate"] <= 1.0
        assert all(c >= 2 + 3 for c in compute)


def test_a_policy_whose_network_does_not_fit_its_observation_is_refused(tmp_path):
    folder = tmp_path / "mismatch"
    task = vehicle.make_task(ROAD, observation="preview")  # a 13-input network ...
    policy = SchedulerPolicy(ALPSpace(T_min=2, T_max=4), PolicyConfig.for_task(task, hidden=(8,)))
    meta = {"seed": 0, "observation": "paper"}  # ... recorded as reading the 5 paper inputs
    save_policy(folder, policy, policy.init(jax.random.key(0)), meta)
    with pytest.raises(validation.InputError, match="has a network for 13 inputs, but its recorded observation"):
        evaluate.policy_scheduler(folder)
    assert cli.main(["evaluate", "--policy", str(folder), "--quiet", "--out", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists()


def test_observation_differing_from_the_policys_is_an_error_naming_both(track_files, policy_dir, tmp_path):
    config = evaluate.EvaluateConfig(policy=str(policy_dir), observation="preview", tracks=track_files, **SIZES)
    with pytest.raises(validation.InputError, match="--observation preview differs from the observation 'paper'"):
        evaluate.run(config, tmp_path / "x", progress=False)
    assert not (tmp_path / "x").exists()
    old = {"seed": 1}  # a file without train_config: paper
    assert evaluate.policy_observation(old) == "paper"
    assert evaluate.policy_observation({"train_config": {"observation": "preview"}}) == "preview"


@pytest.fixture
def bad_track_file(tmp_path) -> str:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"name": "bad", "segments": [[5.0, 0.0]]}))
    return str(path)


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["evaluate", "--method", "lp", "--tracks", "moon"],
            "tracks must be val, dev, test, ood, s, oval, eight, gen-<seed> or a path ending",
        ),
        (["evaluate", "--method", "lp", "--tracks", "BAD"], "field 'start' is missing"),
        (["evaluate", "--method", "lp", "--tracks", "s,no/such.json"], "does not exist"),
        (["evaluate", "--method", "lp", "--seeds", "0"], "seeds must be an integer >= 1, got 0."),
        (["evaluate", "--method", "lp", "--policy", "POLICY"], "exactly one of --policy DIR, --method"),
        (["evaluate", "--tracks", "s"], "got neither."),
        (["evaluate", "--policy", "no/such/policy"], "policy folder no/such/policy does not exist"),
        (["evaluate", "--policy", "POLICY", "--observation", "preview"], "differs from the observation 'paper'"),
        (["evaluate", "--policy", "POLICY", "--T", "5"], "apply to --method, not --policy"),
        (
            ["evaluate", "--method", "lp", "--guard"],
            "--guard applies to --policy on the vehicle task, not to --method or --oracle.",
        ),
        (["evaluate", "--policy", "POLICY", "--best-of", "3"], "--best-of applies to --method, not to --policy"),
        (["evaluate", "--method", "lp", "--best-of", "1"], "best-of k must be an integer >= 2, got 1."),
        (["evaluate", "--method", "lp", "--oracle"], "exactly one of --policy DIR, --method"),
        (["evaluate", "--oracle", "--oracle-tolerance", "1.5"], "the oracle's tolerance must lie in [0, 1), got 1.5."),
        (["evaluate", "--policy", "POLICY", "--guard", "--guard-T", "1"], "the guard's T must be an integer >= 2"),
        (["evaluate", "--method", "vp", "--sigma-max", "1"], "--sigma-max applies to --method lp, not vp."),
        (["evaluate", "--method", "lp", "--sigma-max", "-1"], "sigma_max must be finite and > 0, got -1."),
        (["evaluate", "--method", "lp", "--temperature", "0"], "temperature must be finite and > 0, got 0."),
        (["sweep", "--temperature", "-1"], "temperature must be finite and > 0, got -1."),
        (["sweep", "--tracks", "moon"], "tracks must be val, dev, test, ood, s, oval, eight"),
        (["sweep", "--seeds", "0"], "seeds must be an integer >= 1, got 0."),
        (["sweep", "--tracks", "s", "--policies", "no/such/dir"], "is neither an alpmbd evaluate folder"),
    ],
)
def test_bad_input_is_one_sentence_exit_2_and_no_folder(argv, message, bad_track_file, policy_dir, tmp_path, capsys):
    argv = [bad_track_file if a == "BAD" else str(policy_dir) if a == "POLICY" else a for a in argv]
    out = tmp_path / "out"
    assert cli.main([*argv, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


# -- the sweep ----------------------------------------------------------------------------------
def _fake_evaluate(calls: list):
    """A stand-in for evaluate_episodes: records from the scheduler's T and sigma_max (no compile)."""

    def fake(track_list, scheduler, *, groups=None, seeds=1, seed=0, **_):
        calls.append(scheduler)
        fixed = isinstance(scheduler, evaluate.FixedScheduler)
        T = scheduler.T if fixed else 3
        sigma = scheduler.params.get("sigma_max", 1.0) if fixed else 1.0
        records = [
            {
                "track": t.name,
                "track_index": i,
                "group": (groups or [t.name] * len(track_list))[i],
                "seed": seed + j,
                "reward": -10.0 / T - abs(sigma - 1.0) - 0.1 * j,
                "collision_steps": int(sigma < 1.0),
                "reached_goal": True,
                "steps": 30,
                "nonfinite": False,
                "mean_T": float(T),
                "mean_sigma_max": sigma,
                "ms_per_step": 0.5 * T,
            }
            for i, t in enumerate(track_list)
            for j in range(seeds)
        ]
        return {
            "episodes": records,
            "latency_ms": {str(T): {"median_ms": 0.5 * T, "calls": 20, "source": "measured"}},
            "wall_s": {"compile": 0.0, "episodes": 0.0, "latency": 0.0, "total": 0.0},
            "num_steps": 30,
            "batch": 2,
            "num_episodes": len(records),
            "backend": "cpu",
        }

    return fake


def test_sweep_resumes_finished_points_and_writes_the_front(track_files, policy_dir, tmp_path, monkeypatch):
    calls: list = []
    monkeypatch.setattr(evaluate, "evaluate_episodes", _fake_evaluate(calls))
    out = tmp_path / "sweep"
    config = sweep.SweepConfig(tracks=track_files, quick=True, policies=(str(policy_dir),), **SIZES)
    payload = sweep.run(config, out, progress=False)
    grid = sweep.grid_points(sweep.QUICK_GRID)
    assert len(calls) == len(grid) + 1 == 9 and payload["resumed_points"] == 0
    book = records.read_book(out / sweep.POINTS_BOOK)
    assert list(book) == [p.name for p in grid] + ["alp0-alp-tiny"] and not (out / "points").exists()
    names = [p["name"] for p in payload["points"]]
    assert names[:4] == ["lp-sigma0.5-T3", "lp-sigma0.5-T5", "lp-sigma1.8-T3", "lp-sigma1.8-T5"]
    assert names[4:] == ["vp-T3", "vp-T5", "mppi-T3", "cem-T3", "alp0-alp-tiny"]
    assert payload["points"][-1]["kind"] == "alp" and payload["points"][-1]["scheduler"]["seed"] == 7
    # reward -10/T - |sigma - 1|: the T=5 points with sigma 1 (VP/ALP have sigma 1 here) dominate
    assert set(payload["pareto"]["T"]) <= set(names) and "vp-T5" in payload["pareto"]["T"]
    assert (out / "pareto.png").stat().st_size > 10_000
    md = (out / "pareto.md").read_text()
    table, rest = md.split("## Pareto front: reward against mean T per step")
    assert table.count("| lp-sigma") == 4  # the points table: one row per LP point
    risk_table = rest.split("### Risk of alp0-alp-tiny against every fixed schedule")[1]
    assert risk_table.count("| lp-sigma") == 4 and risk_table.count("| vp-T") == 2  # ALP against every fixed point
    assert json.loads((out / "sweep.json").read_text())["points"][0]["summary"]["episodes"] == 2

    records.write_book(out / sweep.POINTS_BOOK, {n: r for n, r in book.items() if n != "vp-T5"})
    calls.clear()
    again = sweep.run(config, out, progress=False)
    assert [s.T for s in calls] == [5] and again["resumed_points"] == len(grid)  # only the deleted point
    resumed = records.read_book(out / sweep.POINTS_BOOK)
    assert all(resumed[n] == r for n, r in book.items() if n != "vp-T5")
    assert again["points"] == payload["points"]

    # a folder written before the book (one points/<name>.json per point) resumes too
    legacy = tmp_path / "legacy"
    for name, record in book.items():
        io.write_json(legacy / "points" / f"{name}.json", record)
    (legacy / "config.json").write_text((out / "config.json").read_text())
    calls.clear()
    assert sweep.run(config, legacy, progress=False)["resumed_points"] == len(grid) + 1 and calls == []

    with pytest.raises(validation.InputError, match=r"holds a sweep with seeds=1, this run has seeds=2"):
        sweep.run(sweep.SweepConfig(tracks=track_files, quick=True, seeds=2, **SIZES), out, progress=False)


def test_sweep_places_an_evaluate_folder_and_refuses_one_on_other_episodes(track_files, tmp_path, monkeypatch):
    monkeypatch.setattr(evaluate, "evaluate_episodes", _fake_evaluate([]))
    folder = tmp_path / "eval-alp"
    for name, payload in (
        (
            "config.json",
            {
                "tracks": track_files,
                "seeds": 1,
                "seed": 0,
                "num_samples": 8,
                "horizon": 8,
                "temperature": vehicle.TEMPERATURE,
            },
        ),
        ("episodes.json", {"method": "ALP-MBD", "episodes": _fake_evaluate([])([ROAD, BLOCKED], None)["episodes"]}),
        (
            "summary.json",
            {
                "method": "ALP-MBD",
                "scheduler": {"kind": "policy", "path": "p/alp-s", "seed": 3},
                "summary": evaluate.summarize(_fake_evaluate([])([ROAD, BLOCKED], None)["episodes"]),
                "latency_ms": {},
                "wall_s": {},
            },
        ),
    ):
        (folder / name).parent.mkdir(exist_ok=True)
        (folder / name).write_text(json.dumps(payload))
    config = sweep.SweepConfig(tracks=track_files, quick=True, policies=(str(folder),), **SIZES)
    payload = sweep.run(config, tmp_path / "s1", progress=False)
    assert payload["points"][-1]["name"] == "alp0-eval-alp" and payload["points"][-1]["scheduler"]["seed"] == 3
    (alp,) = payload["target"]["policies"]  # the target check pairs its episodes with the fixed points
    assert alp["name"] == "alp0-eval-alp" and alp["compared"]
    assert all(c["difference"]["n"] >= 1 for c in alp["compared"])
    other = sweep.SweepConfig(tracks=track_files, quick=True, policies=(str(folder),), num_samples=16, horizon=8)
    with pytest.raises(validation.InputError, match="has num_samples=8, the sweep num_samples=16"):
        sweep.run(other, tmp_path / "s2", progress=False)
    assert not (tmp_path / "s2").exists()
    fewer = json.loads((folder / "summary.json").read_text())
    fewer["summary"]["episodes"] = 1  # e.g. made on an earlier, smaller set of the same name
    (folder / "summary.json").write_text(json.dumps(fewer))
    with pytest.raises(validation.InputError, match="has 1 episodes, the sweep 2; evaluate it on the sweep's"):
        sweep.run(config, tmp_path / "s3", progress=False)


def test_sweep_retime_remeasures_every_grid_point_and_rewrites_its_ms_per_step(track_files, tmp_path, monkeypatch):
    monkeypatch.setattr(evaluate, "evaluate_episodes", _fake_evaluate([]))
    out = tmp_path / "sweep"
    config = sweep.SweepConfig(tracks=track_files, quick=True, **SIZES)
    sweep.run(config, out, progress=False)
    before = records.read_book(out / sweep.POINTS_BOOK)["lp-sigma0.5-T3"]
    measured: list = []

    def fake_latency(task, scheduler, mpc_config, track, calls, seed):
        measured.append((scheduler.method.name, scheduler.T, mpc_config.horizon, calls))
        return {scheduler.T: {"median_ms": 100.0 + scheduler.T, "calls": calls, "source": "measured"}}

    monkeypatch.setattr(evaluate, "fixed_latency", fake_latency)
    payload = sweep.run(dataclasses.replace(config, retime=True), out, progress=False)
    assert len(measured) == len(sweep.grid_points(sweep.QUICK_GRID)) and {m[2] for m in measured} == {8}
    after = records.read_book(out / sweep.POINTS_BOOK)["lp-sigma0.5-T3"]
    assert before["summary"]["mean_ms_per_step"] != 103.0 and after["summary"]["mean_ms_per_step"] == 103.0
    assert {e["ms_per_step"] for e in after["episodes"]} == {103.0} and "retimed" in after
    assert after["summary"]["reward"] == before["summary"]["reward"]  # only the timing changes
    row = next(r for r in payload["points"] if r["name"] == "lp-sigma0.5-T3")
    assert row["summary"]["mean_ms_per_step"] == 103.0


def test_sweep_end_to_end_on_two_tracks_and_two_points(track_files, policy_dir, tmp_path, monkeypatch):
    grid = sweep.Grid(lp_sigmas=(1.0,), lp_Ts=(3,), vp_Ts=(3,), baselines=())
    monkeypatch.setattr(sweep, "QUICK_GRID", grid)
    evaluated = evaluate.run(
        evaluate.EvaluateConfig(policy=str(policy_dir), tracks=track_files, batch=2, **SIZES),
        tmp_path / "eval-alp",
        progress=False,
    )
    config = sweep.SweepConfig(tracks=track_files, quick=True, policies=(str(tmp_path / "eval-alp"),), **SIZES)
    payload = sweep.run(config, tmp_path / "sweep", progress=False)
    assert [p["name"] for p in payload["points"]] == ["lp-sigma1-T3", "vp-T3", "alp0-eval-alp"]
    lp = records.read_book(tmp_path / "sweep" / sweep.POINTS_BOOK)["lp-sigma1-T3"]
    assert len(lp["episodes"]) == 2 and lp["summary"]["mean_T"] == 3.0
    assert set(lp["code_revision"]) == {"commit", "dirty"}
    # the same episodes as alpmbd evaluate gives for that schedule
    alone = evaluate.evaluate_episodes(
        evaluate.resolve_tracks(track_files)[0], evaluate.fixed_scheduler("lp", 3, {"sigma_max": 1.0}, 8), horizon=8
    )
    assert [e["reward"] for e in lp["episodes"]] == [e["reward"] for e in alone["episodes"]]
    (alp,) = payload["target"]["policies"]
    assert alp["reward"] == evaluated["summary"]["reward"] and len(alp["all_compared"]) == 2
    blocked = [e for e in lp["episodes"] if e["track"] == "blocked"]
    assert blocked[0]["collision_steps"] > 0  # both collide on the blocked road: not "only ALP"
    assert all(c["a_collides_only"] == 0 for c in alp["all_compared"])
    md = (tmp_path / "sweep" / "pareto.md").read_text()
    assert "### Risk of alp0-eval-alp against every fixed schedule" in md


def test_evaluate_against_another_evaluation_reports_the_paired_risk(track_files, tmp_path, capsys):
    from alpmbd.evaluation import risk

    base = ["evaluate", "--tracks", track_files, "--seeds", "2", "--batch", "3", *CLI_SIZES]
    assert cli.main([*base, "--method", "vp", "--T", "3", "--out", str(tmp_path / "vp")]) == 0
    capsys.readouterr()
    argv = [*base, "--method", "lp", "--T", "3", "--sigma-max", "1", "--against", str(tmp_path / "vp")]
    assert cli.main([*argv, "--out", str(tmp_path / "lp")]) == 0
    line = next(s for s in capsys.readouterr().out.splitlines() if s.startswith("against vp:"))
    assert "over 2 tracks" in line and "episodes only this collides" in line
    summary = json.loads((tmp_path / "lp" / "summary.json").read_text())
    mine = json.loads((tmp_path / "lp" / "episodes.json").read_text())["episodes"]
    theirs = json.loads((tmp_path / "vp" / "episodes.json").read_text())["episodes"]
    expected = risk.compare(mine, theirs)
    got = summary["against"]["vp"]
    assert got["difference"] == expected["difference"] and got["worst"] == expected["worst"]
    assert got["scheduler"]["method"] == "vp"
    other = ["evaluate", "--tracks", track_files, "--seeds", "1", *CLI_SIZES, "--method", "lp", "--T", "3"]
    assert cli.main([*other, "--against", str(tmp_path / "vp"), "--out", str(tmp_path / "x")]) == 2
    assert "has seeds=2, this evaluation seeds=1" in capsys.readouterr().err and not (tmp_path / "x").exists()


def test_the_sweep_places_oracle_and_best_of_k_evaluations(track_files, tmp_path, monkeypatch):
    from alpmbd.evaluation import oracle

    monkeypatch.setattr(sweep, "QUICK_GRID", sweep.Grid(lp_sigmas=(1.0,), lp_Ts=(3,), vp_Ts=(), baselines=()))
    folders = []
    for name, kwargs in (
        ("oracle", {"oracle": True}),
        ("best", {"method": "lp", "T": 3, "sigma_max": 1.0, "best_of": 2}),
    ):
        config = evaluate.EvaluateConfig(tracks=track_files, oracle_tolerance=0.1, **kwargs, **SIZES)
        if name == "oracle":  # a tiny grid for the test's speed, the rest as the command builds it
            grid = oracle.OracleGrid(Ts=(2, 3), sigmas=(0.3,))
            monkeypatch.setattr(evaluate.EvaluateConfig, "oracle_grid", lambda self, g=grid: g)
        evaluate.run(config, tmp_path / name, progress=False)
        folders.append(str(tmp_path / name))
    config = sweep.SweepConfig(tracks=track_files, quick=True, policies=tuple(folders), **SIZES)
    payload = sweep.run(config, tmp_path / "sweep", progress=False)
    md = (tmp_path / "sweep" / "pareto.md").read_text()
    assert "T in [2, 3], sigma_max in [0.3], tolerance 0.1" in md and "T=3, sigma_max=1, best of 2" in md
    kinds = {p["name"]: p["kind"] for p in payload["target"]["policies"]}
    assert kinds == {"alp0-oracle": "oracle", "alp1-best": "best_of"}
    assert payload["target"]["headroom"]["oracle"] == "alp0-oracle"
    assert (tmp_path / "sweep" / "pareto.png").stat().st_size > 10_000
