"""The ``alpmbd`` command line: one entry point, one subcommand per job.

Bad input ends with one sentence on stderr and exit status 2 (no traceback).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from alpmbd import schedules, validation


def _new_run_dir(kind: str) -> Path:
    return Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"


def _cmd_schedule(args: argparse.Namespace) -> int:
    if args.kind == "vp":
        if args.sigma_max is not None:
            raise validation.InputError("--sigma-max applies to the lp schedule, not vp.")
        schedule = schedules.make_schedule(
            "vp",
            beta0=schedules.DEFAULT_BETA0 if args.beta0 is None else args.beta0,
            beta1=schedules.DEFAULT_BETA1 if args.beta1 is None else args.beta1,
        )
    else:
        if args.beta0 is not None or args.beta1 is not None:
            raise validation.InputError("--beta0/--beta1 apply to the vp schedule, not lp.")
        sigma_max = schedules.DEFAULT_SIGMA_MAX if args.sigma_max is None else args.sigma_max
        schedule = schedules.make_schedule("lp", sigma_max=sigma_max)
    std = schedule.stds(args.T)
    payload = {"kind": args.kind, "T": args.T, "std": [float(s) for s in std]}
    if args.kind == "vp":
        payload.update(beta0=float(schedule.beta0), beta1=float(schedule.beta1))
    else:
        payload.update(sigma_max=float(schedule.sigma_max))
    if args.json:
        print(json.dumps(payload))
    else:
        params = ", ".join(f"{k}={v:g}" for k, v in payload.items() if k not in ("kind", "T", "std"))
        print(f"{args.kind.upper()} schedule, T={args.T} ({params}): proposal std per level")
        for level, s in enumerate(std):
            note = "  (clean level, never sampled)" if level == 0 else ""
            print(f"  level {level:4d}: {s:.6g}{note}")
    if args.plot:
        _plot_schedule(std, args.kind, args.T, Path(args.plot))
        if not args.json:
            print(f"plot: {args.plot}")
    return 0


def _plot_schedule(std, kind: str, T: int, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.2))
    ax.plot(range(len(std)), std, "o-")
    ax.set_xlabel("level i")
    ax.set_ylabel("proposal std sigma_i")
    ax.set_title(f"{kind.upper()} schedule, T = {T}")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _numerics_table(records: list[dict]) -> str:
    lines = [
        f"{'example':<10} {'method':<6} {'T':>3} {'max std':>8} {'optimum':>16} {'final x (mean+-std)':>22} "
        f"{'|err| mean':>10} {'regret':>8}",
    ]
    for r in records:
        opt = "/".join(f"{x:+.3f}" for x in r["optimum_x"])
        final = f"{r['final_x_mean']:+.3f} +- {r['final_x_std']:.3f}"
        lines.append(
            f"{r['example']:<10} {r['method'].upper() + '-MBD':<6} {r['T']:>3} {r['max_std']:>8.3f} {opt:>16} "
            f"{final:>22} {r['abs_error_mean']:>10.4f} {r['regret_mean']:>8.4f}"
        )
    return "\n".join(lines)


def _run_numerics(quick: bool, seeds: int | None, out: Path) -> list[dict]:
    from alpmbd.experiments import numerics_1d

    config = numerics_1d.QUICK if quick else numerics_1d.Numerics1DConfig()
    if seeds is not None:
        validation.check_int_at_least("--seeds", seeds, 1)
        config = numerics_1d.Numerics1DConfig(
            seeds=seeds,
            num_samples=config.num_samples,
            beta0=config.beta0,
            beta1=config.beta1,
            sigma_max=config.sigma_max,
            seed=config.seed,
        )
    records = numerics_1d.main(config, out)
    print(_numerics_table(records))
    for claim, holds in numerics_1d.claims(records).items():
        print(f"  {'holds' if holds else 'FAILS'}: {claim}")
    print(f"results: {out / 'numerics_1d.json'}\nfigure:  {out / 'numerics_1d.png'}")
    return records


def _cmd_numerics(args: argparse.Namespace) -> int:
    _run_numerics(args.quick, args.seeds, Path(args.out) if args.out else _new_run_dir("numerics"))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from alpmbd.experiments import generalization, table2

    out = Path(args.out) if args.out else _new_run_dir("demo")
    seeds = 2
    print(f"alpmbd demo: ALP-MBD (shipped policy) vs VP-MBD and LP-MBD on the S track, {seeds} seeds\n")
    payload = table2.run(table2.Table2Config(seeds=seeds), out / "table2", progress=not args.quiet)
    print(table2.to_markdown(payload))
    print("the same policy on the unseen oval track:")
    gen = generalization.run(generalization.GeneralizationConfig(), out / "generalize", progress=not args.quiet)
    print(generalization.format_analysis(gen))
    print(f"\nresults: {out / 'table2' / 'table2.md'}, {out / 'table2' / 'table2.json'}")
    print(f"figures: {out / 'table2' / 'table2.png'}, {out / 'generalize' / 'generalization.png'}")
    return 0


def _cmd_vehicle(args: argparse.Namespace) -> int:
    from alpmbd.experiments import vehicle_tracking

    config = vehicle_tracking.VehicleRunConfig(
        method=args.method,
        track=args.track,
        T=args.T,
        sigma_max=args.sigma_max,
        beta0=args.beta0,
        beta1=args.beta1,
        sigma=args.sigma,
        seeds=args.seeds,
        num_samples=args.samples,
        horizon=args.horizon,
    )
    config.make_method()  # checks the schedule parameters before any work
    out = Path(args.out) if args.out else _new_run_dir("vehicle")
    payload = vehicle_tracking.main(config, out, progress=not args.quiet)
    print(vehicle_tracking.format_summary(payload))
    print(f"results: {out / 'vehicle.json'}\nfigure:  {out / 'vehicle.png'}\nanimation: {out / 'vehicle.gif'}")
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from alpmbd.experiments import train_scheduler as ts

    if args.resume:
        out = Path(args.resume)
        state, rows = ts.train(ts.TrainConfig(), out, resume=True, progress=not args.quiet, extend_steps=args.steps)
    else:
        ppo_fields = {
            k: v
            for k, v in (("num_envs", args.envs), ("num_steps", args.rollout), ("seed", args.seed))
            if v is not None
        }
        base = ts.TrainConfig()
        config = ts.TrainConfig(
            scheduler=args.scheduler,
            track=args.track,
            w_T=base.w_T if args.w_T is None else args.w_T,
            ppo=dataclasses.replace(base.ppo, **ppo_fields),
        )
        if args.steps is not None:
            config = ts.with_total_steps(config, args.steps)
        out = Path(args.out) if args.out else _new_run_dir(f"train-{args.scheduler}")
        state, rows = ts.train(config, out, progress=not args.quiet)
    s = ts.summary(rows)
    fmt = lambda d: ", ".join(f"{k}={'n/a' if v is None else f'{v:.3f}'}" for k, v in d.items())  # noqa: E731
    print(f"trained {int(state.iteration)} iterations into {out}")
    print(f"  first 5 iterations: {fmt(s['first'])}\n  last 5 iterations:  {fmt(s['last'])}")
    print(f"policy: {out / 'policy.npz'} (+ policy.json)\ncurve:  {out / 'curve.csv'}, {out / 'curve.png'}")
    return 0


def _cmd_table2(args: argparse.Namespace) -> int:
    from alpmbd.experiments import table2

    defaults = table2.Table2Config()
    config = table2.Table2Config(policy=args.policy or defaults.policy, seeds=args.seeds, track=args.track)
    out = Path(args.out) if args.out else _new_run_dir("table2")
    payload = table2.run(config, out, progress=not args.quiet)
    print(table2.to_markdown(payload))
    print(f"results: {out / 'table2.json'}, {out / 'table2.md'}\nfigure:  {out / 'table2.png'}")
    return 0


def _cmd_generalize(args: argparse.Namespace) -> int:
    from alpmbd.experiments import generalization, table2

    config = generalization.GeneralizationConfig(
        policy=args.policy or str(table2.SHIPPED_POLICY), track=args.track, seeds=args.seeds
    )
    out = Path(args.out) if args.out else _new_run_dir("generalize")
    payload = generalization.run(config, out, progress=not args.quiet)
    print(generalization.format_analysis(payload))
    print(f"results: {out / 'generalization.json'}\nfigure:  {out / 'generalization.png'}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``alpmbd`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(prog="alpmbd", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("schedule", help="print a schedule's proposal std per level (0 .. T-1)")
    p.add_argument("kind", choices=["vp", "lp"])
    p.add_argument("--T", type=int, required=True, help="number of noise levels, clean level included (>= 2)")
    p.add_argument("--beta0", type=float, default=None, help=f"VP first beta in (0, 1) [{schedules.DEFAULT_BETA0}]")
    p.add_argument("--beta1", type=float, default=None, help=f"VP last beta in (0, 1) [{schedules.DEFAULT_BETA1}]")
    p.add_argument("--sigma-max", type=float, default=None, help=f"LP max std > 0 [{schedules.DEFAULT_SIGMA_MAX}]")
    p.add_argument("--json", action="store_true", help='print {"kind", "T", "std": [level 0 .. T-1]}')
    p.add_argument("--plot", default=None, metavar="FILE", help="also save a PNG plot of the stds")
    p.set_defaults(func=_cmd_schedule)

    p = sub.add_parser("numerics", help="the paper's 1-D numerical study (Fig. 1-D)")
    p.add_argument("--quick", action="store_true", help="20 seeds, 512 samples (default: 100 seeds, 1024)")
    p.add_argument("--seeds", type=int, default=None, help="override the number of seeds (>= 1)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/numerics-<time>]")
    p.set_defaults(func=_cmd_numerics)

    from alpmbd.experiments import numerics_2d, table1

    numerics_2d.add_subcommand(sub)
    table1.add_subcommand(sub)

    p = sub.add_parser("vehicle", help="receding-horizon vehicle tracking with a fixed-schedule method")
    p.add_argument("--method", default="lp", help="vp, lp, mppi or cem [lp]")
    p.add_argument("--track", default="s", help="s, oval or eight [s]")
    p.add_argument("--T", type=int, default=17, help="noise levels per solve, >= 2 [17]")
    p.add_argument("--sigma-max", type=float, default=schedules.DEFAULT_SIGMA_MAX, help="LP top std > 0 [1.8]")
    p.add_argument("--beta0", type=float, default=schedules.DEFAULT_BETA0, help="VP first beta [1e-4]")
    p.add_argument("--beta1", type=float, default=schedules.DEFAULT_BETA1, help="VP last beta [1e-2]")
    p.add_argument("--sigma", type=float, default=0.3, help="MPPI/CEM constant std > 0 [0.3]")
    p.add_argument("--seeds", type=int, default=5, help="episodes, >= 1 [5]")
    p.add_argument("--samples", type=int, default=100, help="samples per level N >= 1 [100]")
    p.add_argument("--horizon", type=int, default=50, help="planning horizon H >= 1 [50]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/vehicle-<time>]")
    p.set_defaults(func=_cmd_vehicle)

    p = sub.add_parser("train", help="train the ALP/AVP scheduler with PPO on the vehicle task")
    p.add_argument("--scheduler", default="alp", help="alp or avp [alp]")
    p.add_argument("--track", default="s", help="training track [s]")
    p.add_argument(
        "--steps",
        type=int,
        default=None,
        help="total environment steps (sets the iterations; with --resume, raises them)",
    )
    p.add_argument("--w-T", dest="w_T", type=float, default=None, help="compute-penalty weight >= 0 [0.02]")
    p.add_argument("--envs", type=int, default=None, help="parallel environments >= 1 [8]")
    p.add_argument("--rollout", type=int, default=None, help="steps per environment per iteration >= 1 [64]")
    p.add_argument("--seed", type=int, default=None, help="seed [0]")
    p.add_argument("--resume", default=None, metavar="DIR", help="continue an interrupted run in DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="run folder [runs/train-<scheduler>-<time>]")
    p.set_defaults(func=_cmd_train)

    p = sub.add_parser("table2", help="the paper's Table II: VP-MBD, LP-MBD and ALP-MBD on the S track")
    p.add_argument("--policy", default=None, metavar="DIR", help="trained policy folder [the shipped one]")
    p.add_argument("--track", default="s", help="track [s]")
    p.add_argument("--seeds", type=int, default=5, help="episodes per method >= 1 [5]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/table2-<time>]")
    p.set_defaults(func=_cmd_table2)

    p = sub.add_parser("generalize", help="the S-trained ALP policy on an unseen track (oval)")
    p.add_argument("--policy", default=None, metavar="DIR", help="trained policy folder [the shipped one]")
    p.add_argument("--track", default="oval", help="track [oval]")
    p.add_argument("--seeds", type=int, default=1, help="episodes >= 1 [1]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/generalize-<time>]")
    p.set_defaults(func=_cmd_generalize)

    p = sub.add_parser("demo", help="the README's demo: ALP-MBD with the shipped policy on the S and oval tracks")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder [runs/demo-<time>]")
    p.set_defaults(func=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (2 for bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except validation.InputError as err:
        print(f"alpmbd {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"alpmbd {args.command}: interrupted; results written so far are kept.", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
