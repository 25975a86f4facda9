"""Where a compiled loop's time goes: its kernels, attributed to the ``jax.named_scope`` parts they came from.

XLA fuses the operations of a ``while`` loop's body into kernels; on a CPU the profiler's
trace (``jax.profiler.trace``) has one event per kernel launch, named as in the compiled
module's text. :func:`loop_kernel_parts` reads that text and says, for every kernel of the
body, how many of its operations each named part contributed (``reward/track``, ``noise``,
...; operations outside any scope count as ``"loop"``, and so does a kernel none of whose
operations carries a name, as XLA's own rewrites make them). :func:`trace_us` runs a function
under the profiler and totals the events by name, and :func:`time_by_part` splits each
kernel's time between its parts by operation count (an approximation where a kernel mixes
parts: the operations of one kernel are not equally expensive).

The sampler names its parts (``noise``, ``reward``, ``weights``, ``update``), and so does the
vehicle task inside ``reward`` (``rollout``, ``track``, ``collision``); name the parts of your
own reward with ``jax.named_scope`` to see them. ``benchmarks/step_profile.py`` uses this on a
vehicle control step.
"""

from __future__ import annotations

import collections
import glob
import gzip
import json
import os
import re
import tempfile
from collections.abc import Callable

import jax

LOOP_PART = "loop"
"""The part of a loop-body operation outside any named scope."""

_BODY = "while/body/"
_HEADER = re.compile(r"^(?:ENTRY )?%(\S+) \(")
_INSTRUCTION = re.compile(r"^\s*(?:ROOT )?%(\S+) = .*? ([\w-]+)\(")
_NOT_KERNELS = frozenset({"get-tuple-element", "parameter", "constant", "tuple", "bitcast"})
_SCOPE_NAME = re.compile(r"[A-Za-z_][\w.-]*")


def computations(hlo: str) -> dict[str, list[str]]:
    """The instruction lines of every computation in a compiled module's text (``compiled.as_text()``), by name."""
    out: dict[str, list[str]] = {}
    name = None
    for line in hlo.splitlines():
        header = _HEADER.match(line)
        if header:
            name = header.group(1)
            out[name] = []
        elif line.startswith("}"):
            name = None
        elif name is not None and " = " in line:
            out[name].append(line)
    return out


def part_of(line: str) -> str | None:
    """The named part of one instruction line of a loop body (``"reward/track"``), or ``None`` outside a loop body.

    Read from the instruction's ``op_name`` metadata: the scopes between ``while/body/`` and
    the primitive's name, without transformation scopes (``jit(...)``) and the names
    ``jnp`` functions give themselves (``"n,nhu->hu"`` of an einsum); :data:`LOOP_PART` where none is left.
    """
    found = re.search(r'op_name="([^"]*)"', line)
    if not found:
        return None
    op_name = found.group(1).split(";")[0]  # XLA joins the names of merged operations with ';'
    if _BODY not in op_name:
        return None
    scopes = op_name.rsplit(_BODY, 1)[1].split("/")[:-1]  # the innermost loop; drop the primitive
    scopes = [s for s in scopes if _SCOPE_NAME.fullmatch(s)]
    return "/".join(scopes) or LOOP_PART


def loop_kernel_parts(hlo: str) -> dict[str, collections.Counter]:
    """Kernels of every ``while`` body in a compiled module's text: kernel name -> operations per named part.

    A kernel is a body instruction that launches work (a fusion, a dot, a copy, ...); a
    fusion's operations are those of the computation it calls. Raises ``ValueError`` if the
    module has no ``while`` loop.
    """
    comps = computations(hlo)
    bodies = re.findall(r" while\(.*?body=%([^,\s]+)", hlo)
    if not bodies:
        raise ValueError("the compiled module has no while loop: nothing to attribute to loop parts.")
    kernels: dict[str, collections.Counter] = {}
    for body in bodies:
        for line in comps[body]:
            found = _INSTRUCTION.match(line)
            if not found or found.group(2) in _NOT_KERNELS:
                continue
            called = re.search(r"calls=%([^,\s}]+)", line)
            lines = comps.get(called.group(1), []) if called else [line]
            parts = collections.Counter(p for p in map(part_of, lines) if p is not None)
            kernels[found.group(1)] = parts or collections.Counter({LOOP_PART: 1})
    return kernels


def trace_us(run: Callable[[int], object], calls: int) -> dict[str, float]:
    """Call ``run(i)`` for ``i < calls`` under ``jax.profiler.trace``; total duration (us) of the events, by name.

    ``run`` must block until its result is ready (``jax.block_until_ready``).
    """
    with tempfile.TemporaryDirectory() as folder:
        with jax.profiler.trace(folder):
            for i in range(calls):
                run(i)
        paths = glob.glob(os.path.join(folder, "**", "*.trace.json.gz"), recursive=True)
        if len(paths) != 1:
            raise RuntimeError(f"jax.profiler.trace wrote {len(paths)} trace files where one was expected.")
        with gzip.open(paths[0]) as f:
            events = json.load(f)["traceEvents"]
    totals: dict[str, float] = collections.defaultdict(float)
    for event in events:
        if event.get("ph") == "X":
            totals[event["name"]] += float(event["dur"])
    return dict(totals)


def time_by_part(kernels: dict[str, collections.Counter], durations: dict[str, float]) -> dict[str, float]:
    """Each part's share of the kernels' time (``durations``' unit): a kernel's time split by operation count."""
    by_part: dict[str, float] = collections.defaultdict(float)
    for name, parts in kernels.items():
        total_ops = sum(parts.values())
        for part, ops in parts.items():
            by_part[part] += durations.get(name, 0.0) * ops / total_ops
    return dict(sorted(by_part.items(), key=lambda kv: -kv[1]))
