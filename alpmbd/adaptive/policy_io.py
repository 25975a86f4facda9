"""Save and load a trained scheduler policy: ``policy.npz`` (parameters) + ``policy.json``.

``policy.json`` holds everything needed to rebuild the networks (action space, network
config) and how the policy was made (training config, seed, the iteration it is from);
the learning curve sits beside it as ``curve.csv``. No pickle anywhere.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any

import jax
import numpy as np

from alpmbd import records
from alpmbd.adaptive import checkpoint
from alpmbd.adaptive.policy import PolicyConfig, SchedulerPolicy
from alpmbd.adaptive.spaces import SPACES, Space
from alpmbd.validation import InputError

FORMAT_VERSION = 1


LEGACY_ALP_SIGMA_PARAM = "clip"
"""``sigma_param`` of an ``alp`` space saved without one: files written before the squash
existed (``alpmbd/policies/alp-s`` among them) were trained with the clipped ``sigma_max``."""


def space_to_dict(space: Space) -> dict:
    """``{"kind": "alp"|"avp"|"acem", ...fields}`` (an ``alp`` space records its ``sigma_param``)."""
    return {"kind": space.kind, **dataclasses.asdict(space)}


def space_from_dict(payload: dict) -> Space:
    """Inverse of :func:`space_to_dict`; an ``alp`` payload without ``sigma_param`` loads as ``"clip"``."""
    payload = dict(payload)
    kind = payload.pop("kind", None)
    if kind not in SPACES:
        raise InputError(f"unknown scheduler kind {kind!r} in policy file; allowed: {', '.join(SPACES)}.")
    if kind == "alp":
        payload.setdefault("sigma_param", LEGACY_ALP_SIGMA_PARAM)
    return SPACES[kind](**payload)


def policy_config_from_dict(payload: dict) -> PolicyConfig:
    """Rebuild a :class:`PolicyConfig` from JSON (lists back to tuples)."""
    return PolicyConfig(**{k: tuple(v) if isinstance(v, list) else v for k, v in payload.items()})


def observation_kind(meta: dict) -> str:
    """The observation a saved policy was trained on: ``meta["observation"]``, else its training
    config's ``observation``, else ``paper`` (every policy written before the field existed)."""
    if isinstance(meta.get("observation"), str):
        return meta["observation"]
    train = meta.get("train_config")
    return str(train.get("observation", "paper")) if isinstance(train, dict) else "paper"


def policy_task(meta: dict) -> str:
    """The task a saved policy was trained on: ``meta["task"]``, else ``vehicle`` (every policy written before
    the field existed was trained on the vehicle)."""
    task = meta.get("task")
    return task if isinstance(task, str) else "vehicle"


def check_policy_task(meta: dict, directory: str | Path, task: str) -> None:
    """Refuse, in one sentence, a policy trained on another task than ``task``."""
    own = policy_task(meta)
    if own != task:
        raise InputError(
            f"the policy in {directory} was trained on task {own!r}, not {task!r}; a scheduler reads its own "
            "task's observation, so it cannot schedule another task."
        )


def save_policy(directory: str | Path, policy: SchedulerPolicy, params: Any, meta: dict) -> None:
    """Write ``policy.npz`` and ``policy.json`` (``meta``: training config, seed, iteration...)."""
    directory = Path(directory)
    checkpoint.save_pytree(directory / "policy.npz", params)
    checkpoint.save_json(
        directory / "policy.json",
        {
            "format_version": FORMAT_VERSION,
            "space": space_to_dict(policy.space),
            "policy": dataclasses.asdict(policy.config),
            **meta,
        },
    )


def is_policy_source(source: str | Path) -> bool:
    """Whether ``source`` holds a saved policy: a folder with ``policy.json``, or a book record ``BOOK.jsonl#NAME``
    with ``policy`` and ``policy.npz`` entries (a packed policy folder, :mod:`alpmbd.records`)."""
    path, name = records.split_ref(source)
    if name is None:
        return (path / "policy.json").is_file()
    return records.has_run(source, ("policy", "policy.npz"))


def load_policy(
    directory: str | Path, expect_kind: str | None = None, expect_task: str | None = None
) -> tuple[SchedulerPolicy, Any, dict]:
    """Read a saved policy folder, or a packed one ``BOOK.jsonl#NAME``; returns ``(policy, params, policy.json
    payload)``.

    Raises:
      InputError: missing/corrupt files, another format, non-finite parameters, another
        scheduler kind than ``expect_kind``, or another task than ``expect_task``
        (:func:`check_policy_task`).
    """
    book, name = records.split_ref(directory)
    if name is not None:
        if not is_policy_source(directory):
            raise InputError(f"{directory} is no packed policy (a record of {book} with policy and policy.npz).")
        with tempfile.TemporaryDirectory() as tmp:
            (folder,) = records.unpack_book(book, tmp, [name])
            try:
                return load_policy(folder, expect_kind, expect_task)
            except InputError as err:
                raise InputError(str(err).replace(str(folder), str(directory))) from None
    directory = Path(directory)
    meta = checkpoint.load_json(directory / "policy.json")
    if not isinstance(meta, dict) or meta.get("format_version") != FORMAT_VERSION:
        raise InputError(f"{directory / 'policy.json'} is not an alpmbd policy file (format {FORMAT_VERSION}).")
    try:
        space = space_from_dict(meta["space"])
        config = policy_config_from_dict(meta["policy"])
    except (KeyError, TypeError) as err:
        raise InputError(f"{directory / 'policy.json'} lacks a valid space/policy entry ({err}).") from None
    if expect_task is not None:
        check_policy_task(meta, directory, expect_task)
    if expect_kind is not None and space.kind != expect_kind:
        raise InputError(f"policy in {directory} is a {space.kind} scheduler, expected {expect_kind}.")
    policy = SchedulerPolicy(space, config)
    template = policy.init(jax.random.PRNGKey(0))
    params = checkpoint.load_pytree(directory / "policy.npz", template)
    leaves, _ = jax.tree_util.tree_flatten_with_path(params)
    for path, leaf in leaves:
        if not np.all(np.isfinite(np.asarray(leaf))):
            raise InputError(
                f"{directory / 'policy.npz'} holds non-finite parameters (NaN or infinity) in "
                f"{jax.tree_util.keystr(path)}; every parameter must be finite."
            )
    return policy, params, meta
