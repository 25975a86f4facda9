"""An offline GIF of a traffic policy driving one scenario: the road, the vehicles where they truly are, the ego
and its planned trajectory, and ``T`` and ``sigma_max`` per step as bars.

Run from the repository root: ``python studies/traffic/overtake_gif.py POLICY --set SET --count N --index I
--out GIF``. Scenario ``I`` of the first ``N`` of ``SET`` is driven with the keys of its episode in ``alpmbd
evaluate --task traffic --episodes N`` (episode ``I``): the same scenario, keys and policy. It runs unbatched,
one compiled control step at a time, so its floating-point rounding can differ from the batched evaluation's
and the two can drift apart slightly (the printed line gives its reward, to compare). The scenario is picked
by a rule, not by its outcome: the first ``overtake`` scenario of the set is index 1 (kind ``i % 4``).
"""

import argparse

from alpmbd import mpc, sampler
from alpmbd.adaptive import AdaptiveController
from alpmbd.evaluation import task_evaluation
from alpmbd.tasks import registry
from alpmbd.tasks.traffic import KINDS, plots


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("policy")
    parser.add_argument("--set", required=True, choices=("val", "test", "ood"))
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--index", type=int, default=1)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    task = registry.make_task("traffic", {"scenarios": args.set, "count": args.count})
    policy = task_evaluation.load_task_policy(args.policy, "traffic", 100, 0.03)
    config = mpc.MPCConfig(horizon=50, sampler=sampler.SamplerConfig(num_samples=100, temperature=0.03))
    controller = AdaptiveController(task, config, policy.policy, policy.params)
    _, keys = task_evaluation.episode_keys(0, args.count)
    state = task.indexed_start(args.index)
    frames = plots.record_episode(task, controller, controller.initial_plan(), keys[args.index], state)
    plots.animate(frames, args.out, T_max=30, sigma_max=1.0)
    kind = KINDS[int(state.scenario.kind)]
    print(
        f"{args.out}: {args.set} scenario {args.index} ({kind}), reward {frames['reward'].sum():.2f}, "
        f"collision steps {int(frames['collision'].sum())}, mean T {frames['T'].mean():.2f}, "
        f"mean sigma_max {frames['sigma_max'].mean():.3f}"
    )


if __name__ == "__main__":
    main()
