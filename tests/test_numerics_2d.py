"""The 2-D study (paper Fig. 2-D): problem numbers, REINFORCE directions, the command's files."""

import argparse
import csv
import dataclasses
import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from alpmbd import validation
from alpmbd.adaptive import distributions, reinforce, spaces
from alpmbd.experiments import numerics_2d
from alpmbd.tasks import numeric2d

SMALL = numerics_2d.Numerics2DConfig(T_max=6, num_samples=32)
"""A small budget: ``T in 2..6``, 32 samples per level."""
QUALITY = numerics_2d.quality_fn(SMALL)
SHARED = reinforce.ReinforceConfig(updates=10, batch=32, w_T=5.0)
"""One REINFORCE config for ALP-MBD and AVP-MBD (and the command test, with fewer updates)."""


# ----------------------------------------------------------------------------- the problem


def test_constraint_and_quality_numbers():
    x = jnp.asarray([[0.0, 0.0], [1.0, 1.0], [0.8, -0.7], [0.4, 0.0], [1.0, -1.0]])
    np.testing.assert_allclose(numeric2d.violation(x), [2.0, 0.0, 0.0, 0.8, 0.0], atol=1e-6)
    assert numeric2d.feasible(x).tolist() == [False, True, True, False, True]
    # the start is infeasible: quality -1 - violation
    assert float(numeric2d.quality(jnp.zeros(2))) == pytest.approx(-3.0)
    # feasible: quality = -J
    assert float(numeric2d.quality(x[2])) == pytest.approx(-float(numeric2d.objective(x[2])))
    Y = x[:, None, :]
    np.testing.assert_allclose(numeric2d.reward(Y), -numeric2d.objective(x), rtol=1e-6)
    np.testing.assert_allclose(numeric2d.constraint(Y), numeric2d.violation(x), rtol=1e-6)


def test_better_mode_is_the_feasible_optimum_and_the_worse_one_is_a_trap_near_the_start():
    opt = np.asarray(numeric2d.optimum())
    np.testing.assert_allclose(opt, [0.8, -0.7], atol=2e-3)
    assert float(numeric2d.objective(jnp.asarray(opt))) == pytest.approx(-1.0, abs=1e-3)
    assert bool(numeric2d.feasible(jnp.asarray(opt)))
    (_, c0, c1, _), (_, w0, w1, _) = numeric2d.MODES
    worse = jnp.asarray([w0, w1])
    assert not bool(numeric2d.feasible(worse))  # the worse mode's centre is infeasible ...
    assert np.linalg.norm([w0, w1]) < np.linalg.norm([c0, c1]) / 2  # ... and much nearer the start
    # its feasible tail gives a local optimum on the constraint line, clearly worse than the optimum
    loc = jnp.asarray(numeric2d.local_optimum())
    assert bool(numeric2d.feasible(loc))
    assert float(numeric2d.violation(loc)) == 0.0 and abs(3 * float(loc[0]) - float(loc[1]) - 2) < 0.01
    assert -0.45 < float(numeric2d.objective(loc)) < -0.3
    # ... in a basin of its own: J rises between it and the optimum
    segment = loc[None] + jnp.linspace(0.0, 1.0, 51)[:, None] * (jnp.asarray(opt) - loc)[None]
    assert float(numeric2d.objective(segment).max()) > float(numeric2d.objective(loc)) + 0.15


# ----------------------------------------------------------------------------- REINFORCE


TRACES = []


def _known_quality(key, T, schedule):
    """Deterministic quality peaked at ``sigma_max = 1``, ``T = 4`` (counts its traces)."""
    TRACES.append(1)
    return -((schedule.sigma_max - 1.0) ** 2) - 0.2 * (T - 4.0) ** 2, jnp.bool_(True)


def test_reinforce_finds_the_optimum_of_a_known_reward_and_compiles_once():
    space = spaces.ALPSpace(T_min=2, T_max=8, sigma_init=2.5, sigma_init_std=0.3)
    config = reinforce.ReinforceConfig(updates=60, batch=32, learning_rate=0.1, w_T=0.0)
    TRACES.clear()
    result = reinforce.train(space, config, _known_quality, jax.random.key(3))
    T, schedule, named = reinforce.mode_schedule(space, result.params)
    assert T == 4
    assert float(schedule.sigma_max) == pytest.approx(1.0, abs=0.25)
    assert named["sigma_max"] == pytest.approx(float(schedule.sigma_max))
    assert len(result.curve) == 61 and result.curve[0]["update"] == 0 and result.curve[-1]["update"] == 60
    assert result.curve[-1]["reward_mean"] > result.curve[1]["reward_mean"]
    assert int(result.state.step) == 60
    assert config.log_std_min <= float(result.params.log_std[0]) <= config.log_std_max
    # another seed and another number of updates reuse the compiled update
    again = reinforce.train(space, dataclasses.replace(config, updates=2), _known_quality, jax.random.key(4))
    assert len(again.curve) == 3
    assert len(TRACES) == 1


def test_reinforce_config_rejects_bad_input():
    with pytest.raises(validation.InputError, match="batch must be an integer >= 2"):
        reinforce.ReinforceConfig(batch=1)
    with pytest.raises(validation.InputError, match="w_T must be finite and >= 0"):
        reinforce.ReinforceConfig(w_T=-1.0)
    with pytest.raises(validation.InputError, match="logits must have shape"):
        reinforce.init_state(
            spaces.ALPSpace(T_max=4),
            reinforce.ReinforceConfig(),
            distributions.ScheduleDist(jnp.zeros(5), jnp.ones(1), jnp.zeros(1)),
        )


@pytest.mark.parametrize("seed", [0, 1])
def test_too_small_sigma_max_increases(seed):
    """From sigma_max = 0.15 the start's infeasible region cannot be left in T <= 6 levels: it grows."""
    space = spaces.ALPSpace(T_max=6, sigma_param="clip")
    start = reinforce.init_params(space)._replace(mean=jnp.asarray([0.15]), log_std=jnp.log(jnp.asarray([0.1])))
    result = reinforce.train(space, SHARED, QUALITY, jax.random.key(seed), params=start)
    assert result.curve[0]["z_mean_0"] == pytest.approx(0.15)
    assert result.curve[-1]["mode_sigma_max"] > 0.5
    assert result.curve[-1]["quality_mean"] > result.curve[1]["quality_mean"] + 0.5


@pytest.fixture(scope="module")
def penalized():
    """ALP-MBD and AVP-MBD trained with the same config and a large ``w_T``, ``T in 2..6``."""
    return {
        kind: reinforce.train(space, SHARED, QUALITY, jax.random.key(0))
        for kind, space in (("alp", spaces.ALPSpace(T_max=6, sigma_param="clip")), ("avp", spaces.AVPSpace(T_max=6)))
    }


def test_compute_penalty_moves_T_down_and_its_absence_moves_T_up(penalized):
    free = reinforce.train(
        spaces.ALPSpace(T_max=6, sigma_param="clip"), dataclasses.replace(SHARED, w_T=0.0), QUALITY, jax.random.key(0)
    )
    for result in (free, penalized["alp"]):
        assert result.curve[0]["T_expected"] == pytest.approx(4.0)  # uniform over 2..6
    assert penalized["alp"].curve[-1]["T_expected"] < 3.5
    assert free.curve[-1]["T_expected"] > 4.3


def test_avp_runs_with_the_same_config_grows_beta1_and_lowers_T_more_slowly(penalized):
    """The default betas are too small for T <= 6: AVP-MBD must grow beta1 before it can cut T."""
    avp = penalized["avp"]
    start, end = avp.curve[0], avp.curve[-1]
    assert start["mode_beta1"] == pytest.approx(1e-2, rel=1e-5)
    assert end["mode_beta1"] > 2 * start["mode_beta1"]
    assert end["quality_mean"] > avp.curve[1]["quality_mean"]
    T, schedule, named = reinforce.mode_schedule(spaces.AVPSpace(T_max=6), avp.params)
    assert set(named) == {"T", "beta0", "beta1"} and 2 <= T <= 6
    # the paper's coupling argument, on this small budget: ALP-MBD cuts T faster
    assert penalized["alp"].curve[-1]["T_expected"] < end["T_expected"] - 0.4


# ----------------------------------------------------------------------------- the command


def test_numerics2d_command_writes_its_files(tmp_path, monkeypatch, capsys):
    tiny = numerics_2d.Numerics2DConfig(
        reinforce=dataclasses.replace(SHARED, updates=3), T_max=6, train_seeds=1, eval_seeds=8, num_samples=32
    )
    monkeypatch.setattr(numerics_2d, "QUICK", tiny)
    parser = argparse.ArgumentParser()
    numerics_2d.add_subcommand(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["numerics2d", "--quick", "--quiet", "--seed", "4", "--out", str(tmp_path)])
    assert args.func(args) == 0
    printed = capsys.readouterr().out
    assert "ALP-MBD" in printed and "AVP-MBD" in printed and "sigma_max=2.11" in printed

    for name in ("numerics_2d.json", "numerics_2d.png", "learning_curve.csv", "learning_curve.png", "config.json"):
        assert (tmp_path / name).stat().st_size > 200, name
    assert json.loads((tmp_path / "config.json").read_text())["seed"] == 4
    payload = json.loads((tmp_path / "numerics_2d.json").read_text())
    assert payload["paper"]["alp"] == {"sigma_max": 2.11, "T": 3}
    assert payload["paper"]["avp"] == {"beta0": 0.000028, "beta1": 0.361, "T": 3}
    for kind, keys in (("alp", {"T", "sigma_max"}), ("avp", {"T", "beta0", "beta1"})):
        rec = payload["methods"][kind]
        assert set(rec["learned"]) == keys and 2 <= rec["learned"]["T"] <= 6
        ev = rec["evaluation"]
        assert ev["T"] == rec["learned"]["T"] and ev["eval_seeds"] == 8
        assert 0.0 <= ev["feasible_rate"] <= 1.0 and ev["distance_mean"] >= 0.0
        assert ev["objective_mean"] >= payload["problem"]["J_optimum"] - 1e-4
        assert rec["paper_params_on_this_problem"]["T"] == 3
    with np.load(tmp_path / "policy_alp.npz") as policy:
        assert policy["logits"].shape == (5,) and policy["mean"].shape == (1,)
    rows = list(csv.DictReader((tmp_path / "learning_curve.csv").open()))
    assert len(rows) == 2 * (3 + 1)
    assert {r["method"] for r in rows} == {"alp", "avp"}
    assert all(r["train_seed"] == "4" for r in rows)


def test_numerics2d_rejects_a_negative_seed(tmp_path):
    parser = argparse.ArgumentParser()
    numerics_2d.add_subcommand(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["numerics2d", "--seed", "-1", "--out", str(tmp_path)])
    with pytest.raises(validation.InputError, match="--seed must be an integer >= 0, got -1."):
        args.func(args)


def test_study_spaces_come_from_the_registry_in_the_study_order():
    assert numerics_2d.METHODS == ("avp", "alp")
    for kind in numerics_2d.METHODS:
        space = SMALL.space(kind)
        assert type(space) is spaces.SPACES[kind] and (space.T_min, space.T_max) == (2, 6)
    with pytest.raises(validation.InputError, match="method must be one of avp, alp; got 'cem'."):
        SMALL.space("cem")
