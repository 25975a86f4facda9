"""One module (or small subpackage) per paper figure or table, all of one shape.

Every experiment module ``m`` in :data:`EXPERIMENTS` provides:

* ``m.COMMAND``: the name of its ``alpmbd`` subcommand;
* ``m.Config``: a frozen dataclass of its settings, validated in ``__post_init__``
  (bad input raises :class:`~alpmbd.validation.InputError` with one sentence); a field declared
  with :func:`alpmbd.experiments.config_args.option` is one of the command's options (its flag,
  type, default, help and choices are the field's);
* ``m.run(config, out, progress=True) -> payload``: does the work and always writes its
  files under ``out`` (atomically, through :mod:`alpmbd.io`); it validates everything
  before it writes anything; ``payload`` is the JSON-able result it wrote;
* ``m.format_summary(payload) -> str``: the text the CLI prints;
* ``m.add_subcommand(subparsers)``: registers its ``alpmbd`` subcommand, whose handler
  (``set_defaults(func=...)``) returns the exit status. Most commands make it one call of
  :func:`alpmbd.experiments.command.add_command` (the shared command runner): the subparser is
  the config's options, the command's own ``arguments`` and ``--quiet``/``--out``, and the
  handler builds the config (or a ``make_config`` hook does: a preset, flags outside the config),
  runs ``m.run`` into the output folder and prints ``m.format_summary`` and the files written.
  ``schedule`` keeps its own handler (it prints and writes no folder); ``evaluate``, ``train``,
  ``table1`` and ``book`` build their parsers and handlers themselves (mutually exclusive
  groups, resume, cell slices, positional folders).

The machinery the commands share (episodes, oracles, statistics, the sweep's fronts) lives in
:mod:`alpmbd.evaluation`; the plotting setup and the CLI's common options in
:mod:`alpmbd.experiments.common`; a method's parameters are flags of every command that takes a
method (:mod:`alpmbd.experiments.method_args`). The CLI (:mod:`alpmbd.cli`) only loops over
:data:`EXPERIMENTS`, and the tests read the commands from it; a new experiment is one module plus
one entry here.
"""

EXPERIMENTS: tuple[str, ...] = (
    "schedule",
    "numerics_1d",
    "numerics_2d",
    "table1",
    "vehicle_tracking",
    "train_scheduler",
    "table2",
    "generalization",
    "evaluate",
    "sweep",
    "book",
    "demo",
)
"""Module names under :mod:`alpmbd.experiments`, in the order ``alpmbd --help`` lists them."""
