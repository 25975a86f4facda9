"""The evaluation sets are pinned, disjoint and sealed; ``--tracks`` refuses a track given twice or a seed past 2^32."""

from __future__ import annotations

import json

import pytest

from alpmbd import cli, validation
from alpmbd.evaluation import track_sets
from alpmbd.experiments import evaluate
from alpmbd.tasks.vehicle import generator, seed_sets, track_files

PINNED = {
    "val": "12ac34a9a5475c07ce53087f42b43192937a1a6bb8df845557e2d7936c5b5275",
    "dev": "be2b6f97c7cd39a315207a37ef77de86fcbe50f2029f4cd6c066bda9865a4906",
    "test": "0989677ec831c3abbfb9c729bf36776c7c9e5251c2da9636ec052eee28ef21c4",
    "ood": "ff688d3286ea99006d13f3a63c5d66ff799c1517a6269906a7c516609d4da4e1",
}
"""SHA-256 of each set's tracks (canonical JSON), taken when the sets were drawn: a change of the generator or of
NumPy's stream that would silently swap a set fails here."""


@pytest.mark.parametrize("group", sorted(PINNED))
def test_every_set_is_pinned_by_its_hash(group):
    assert track_sets.set_hash(track_sets.TRACK_GROUPS[group]()) == PINNED[group]


def test_the_sets_have_their_sizes_and_share_no_track():
    sizes = {g: len(f()) for g, f in track_sets.TRACK_GROUPS.items()}
    assert sizes == {"val": 50, "dev": 50, "test": 100, "ood": 40}
    keys = [track_sets.geometry_key(t) for f in track_sets.TRACK_GROUPS.values() for t in f()]
    bank = {track_sets.geometry_key(t) for t in seed_sets.training_bank(64)}
    assert len(set(keys)) == len(keys) and bank.isdisjoint(keys)
    seeds = [*seed_sets.VALIDATION_SEEDS, *seed_sets.DEV_SEEDS, *seed_sets.TEST_SEEDS, *seed_sets.OOD_SEEDS]
    low, high = seed_sets.TRAINING_SEED_RANGE
    assert len(set(seeds)) == len(seeds) and not any(low <= s < high for s in seeds)


def test_the_ood_set_is_shifted_as_documented():
    ood, train = seed_sets.ood_tracks(), seed_sets.test_tracks()
    assert min(t.length for t in ood) >= 60.0 > max(t.length for t in train)
    assert all(2 <= len(t.obstacles) <= 5 for t in ood) and max(len(t.obstacles) for t in ood) == 5
    for t in ood:  # the gap rule still holds: no road is blocked
        generator.validate_track(t)
    first = [track_files.track_from_json(track_files.track_to_json(t)).obstacles[0] for t in ood]
    near_start = [o for o, t in zip(first, ood, strict=True) if abs(complex(o.cx, o.cy) - complex(*t.start[:2])) < 4.5]
    assert near_start, "some ood episodes start just before an obstacle"


def test_only_test_and_ood_are_sealed_and_say_so():
    assert track_sets.sealed_notice(["val", "dev", "s"]) is None
    notice = track_sets.sealed_notice(["val", "test", "ood", "test"])
    assert notice.startswith("this result opens the sealed set(s) test, ood:") and "choose nothing" in notice


def test_a_track_given_twice_is_refused_also_under_another_name(tmp_path):
    with pytest.raises(validation.InputError, match=r"gives the track 'gen-10003' twice \(in 'gen-10003'"):
        track_sets.resolve_tracks("gen-10003,gen-010003")
    with pytest.raises(validation.InputError, match=r"'gen-10003' twice \(in 'dev' and in 'gen-10003'\)"):
        track_sets.resolve_tracks("dev,gen-10003")
    copy = track_files.save_track(seed_sets.test_tracks()[3], tmp_path / "renamed.json")
    data = json.loads(copy.read_text()) | {"name": "mine"}
    copy.write_text(json.dumps(data))
    with pytest.raises(validation.InputError, match=r"twice \(in 'test' and in '.*renamed.json'\)"):
        track_sets.resolve_tracks(f"test,{copy}")
    assert len(track_sets.resolve_tracks("gen-10003,gen-10004")[0]) == 2


def test_a_generated_seed_past_32_bits_is_refused():
    with pytest.raises(validation.InputError, match=r"seed must lie in \[0, 2\^32 - 1 = 4294967295\], got 4294967296"):
        seed_sets.track_from_seed(2**32)
    with pytest.raises(validation.InputError, match=r"'gen-4294977296', whose seed must lie in \[0, 2\^32 - 1"):
        track_sets.parse_tracks("val,gen-4294977296")  # 2^32 + 10_000 would repeat gen-10000
    assert seed_sets.track_from_seed(2**32 - 1).name == "gen-4294967295"


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "--method", "lp", "--tracks", "gen-4294967296"], "whose seed must lie in [0, 2^32 - 1"),
        (["evaluate", "--method", "lp", "--tracks", "dev,gen-010003"], "gives the track 'gen-10003' twice"),
        (["sweep", "--tracks", "gen-7,gen-07"], "gives the track 'gen-7' twice"),
    ],
)
def test_the_refusals_are_one_sentence_exit_2_and_no_folder(argv, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main([*argv, "--quiet", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_evaluate_and_sweep_default_to_the_validation_set():
    from alpmbd.experiments import sweep

    assert evaluate.EvaluateConfig(method="lp").tracks == "val" == sweep.SweepConfig().tracks
