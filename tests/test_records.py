"""Record books (:mod:`alpmbd.records`): one JSON line per record, atomic locked rewrites, folders in and out."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from alpmbd import io, records, validation


def test_a_book_keeps_records_in_first_written_order_and_replaces_in_place(tmp_path):
    book = tmp_path / "run" / "points.jsonl"
    assert records.read_book(book) == {}
    records.put_record(book, "b", {"x": 1})
    records.put_record(book, "a", [1, 2.5])
    records.put_record(book, "b", {"x": 2})
    assert list(records.read_book(book)) == ["b", "a"]
    assert records.read_book(book) == {"b": {"x": 2}, "a": [1, 2.5]}
    lines = book.read_text().splitlines()
    assert [json.loads(line)["name"] for line in lines] == ["b", "a"]
    assert not [p for p in book.parent.iterdir() if p.name != "points.jsonl"]  # no lock or temporary file left


def test_a_corrupt_line_and_a_bad_name_are_refused_in_one_sentence(tmp_path):
    book = tmp_path / "b.jsonl"
    book.write_text('{"name": "a", "record": 1}\nnot json\n')
    with pytest.raises(validation.InputError, match=r"b.jsonl line 2 is not a record line"):
        records.read_book(book)
    with pytest.raises(validation.InputError, match="non-empty one-line string"):
        records.put_record(tmp_path / "c.jsonl", "", 1)
    with pytest.raises(ValueError):
        records.put_record(tmp_path / "c.jsonl", "nan", float("nan"))
    assert not (tmp_path / "c.jsonl").exists()


def test_processes_writing_one_book_at_once_lose_no_record(tmp_path):
    book = tmp_path / "cells.jsonl"
    code = (
        "import sys; from alpmbd import records\n"
        "for i in range(40): records.put_record(sys.argv[1], f'{sys.argv[2]}-{i}', i)\n"
    )
    procs = [subprocess.Popen([sys.executable, "-c", code, str(book), tag]) for tag in ("p", "q", "r")]
    assert [p.wait(timeout=120) for p in procs] == [0, 0, 0]
    assert sorted(records.read_book(book)) == sorted(f"{t}-{i}" for t in "pqr" for i in range(40))


def test_folders_pack_into_a_book_and_unpack_to_the_same_json(tmp_path):
    for name, value in (("lp-T13", 1.5), ("oracle", -2.0)):
        io.write_json(tmp_path / "runs" / name / "summary.json", {"mean": value})
        io.write_json(tmp_path / "runs" / name / "episodes.json", [{"reward": value}])
    book = tmp_path / "evals.jsonl"
    records.pack_folders({n: tmp_path / "runs" / n for n in ("lp-T13", "oracle")}, book)
    assert records.read_book(book)["oracle"] == {"episodes": [{"reward": -2.0}], "summary": {"mean": -2.0}}
    [folder] = records.unpack_book(book, tmp_path / "back", ["lp-T13"])
    assert io.read_json(folder / "summary.json") == {"mean": 1.5}
    assert io.read_json(folder / "episodes.json") == [{"reward": 1.5}]
    with pytest.raises(validation.InputError, match="has no record 'nope'"):
        records.unpack_book(book, tmp_path / "back", ["nope"])
    with pytest.raises(validation.InputError, match="has no .json file"):
        records.pack_folders({"empty": tmp_path / "nothing"}, book)


def test_committed_books_parse(repo_root: Path = Path(__file__).resolve().parents[1]):
    books = sorted((repo_root / "results").rglob(f"*{records.BOOK_SUFFIX}"))
    assert books, "the committed results hold their records as books"
    for book in books:
        assert records.read_book(book), f"{book} is empty"


def test_the_book_command_packs_lists_and_unpacks_run_folders(tmp_path, capsys):
    from alpmbd import cli

    for name in ("a", "b"):
        io.write_json(tmp_path / "runs" / "study" / name / "summary.json", {"run": name})
    book = str(tmp_path / "study.jsonl")
    folders = [str(tmp_path / "runs" / "study" / n) for n in ("a", "b")]
    assert cli.main(["book", "pack", book, *folders, "--root", str(tmp_path / "runs")]) == 0
    assert "2 run(s) packed" in capsys.readouterr().out
    assert cli.main(["book", "list", book]) == 0
    assert capsys.readouterr().out.split() == ["study/a", "study/b"]
    assert cli.main(["book", "unpack", book, str(tmp_path / "back"), "--name", "study/b"]) == 0
    assert io.read_json(tmp_path / "back" / "study" / "b" / "summary.json") == {"run": "b"}
    assert not (tmp_path / "back" / "study" / "a").exists()
    assert records.read_run(f"{book}#study/a", ("summary",)) == {"summary": {"run": "a"}}
    assert records.has_run(f"{book}#study/a", ("summary",)) and not records.has_run(f"{book}#study/a", ("config",))
    assert records.run_name(f"{book}#study/a") == "a"
    assert cli.main(["book", "pack", str(tmp_path / "x.json"), folders[0]]) == 2
    assert "book must be a .jsonl file, got" in capsys.readouterr().err
    assert cli.main(["book", "pack", book, folders[0], str(tmp_path / "nope")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_a_policy_folder_packs_with_its_npz_and_loads_in_place_from_the_book(tmp_path):
    import jax
    import numpy as np

    from alpmbd.adaptive import ALPSpace, PolicyConfig, SchedulerPolicy, policy_io

    policy = SchedulerPolicy(ALPSpace(T_min=2, T_max=6), PolicyConfig(hidden=(4,), obs_scale=(1.0,) * 3))
    params = policy.init(jax.random.PRNGKey(3))
    policy_io.save_policy(tmp_path / "run", policy, params, {"task": "vehicle", "iteration": 7})
    book = tmp_path / "training.jsonl"
    (record,) = records.pack_folders({"run": tmp_path / "run"}, book).values()
    assert sorted(record) == ["policy", "policy.npz"] and set(record["policy.npz"]) == {"base64"}
    (back,) = records.unpack_book(book, tmp_path / "out")
    assert (back / "policy.npz").read_bytes() == (tmp_path / "run" / "policy.npz").read_bytes()
    ref = f"{book}#run"
    assert policy_io.is_policy_source(ref) and not policy_io.is_policy_source(f"{book}#other")
    _, loaded, meta = policy_io.load_policy(ref, expect_task="vehicle")
    assert meta["iteration"] == 7
    for a, b in zip(jax.tree_util.tree_leaves(loaded), jax.tree_util.tree_leaves(params), strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    wrong_task = f"the policy in {ref} was trained on task 'vehicle', not 'traffic'"
    with pytest.raises(validation.InputError, match=wrong_task):  # the error names the reference, not a scratch folder
        policy_io.load_policy(ref, expect_task="traffic")
    records.put_record(book, "bad", {"policy": record["policy"], "policy.npz": {"base64": "not base64!"}})
    with pytest.raises(validation.InputError, match="record 'bad' of .* holds a bad binary file 'policy.npz'"):
        records.unpack_book(book, tmp_path / "out2", ["bad"])
