"""The machinery the experiment commands share: episodes, schedulers and oracles, statistics, sweeps' fronts.

* episodes: :mod:`~alpmbd.evaluation.batched_episodes` (the vehicle's track sets under one ``jit``/``vmap``),
  :mod:`~alpmbd.evaluation.episode_schedulers`, :mod:`~alpmbd.evaluation.episode_runners`,
  :mod:`~alpmbd.evaluation.task_evaluation` (any registered task from its random starts),
  :mod:`~alpmbd.evaluation.track_sets` (val, dev and the sealed test / ood);
* oracles: :mod:`~alpmbd.evaluation.oracle` (per-step plan oracle, best-of-K),
  :mod:`~alpmbd.evaluation.lookahead_oracle` (closed-loop look-ahead);
* statistics: :mod:`~alpmbd.evaluation.statistics`, :mod:`~alpmbd.evaluation.risk` (paired regret, worst
  episode, tail), :mod:`~alpmbd.evaluation.evaluation_summary`;
* fronts: :mod:`~alpmbd.evaluation.sweep_target` (the target check), :mod:`~alpmbd.evaluation.sweep_report`,
  :mod:`~alpmbd.evaluation.pareto_plot`.

The commands (:mod:`alpmbd.experiments`) import from here; nothing here imports a command.
"""
