"""Figures of the 2-D study (:mod:`alpmbd.experiments.numerics_2d`).

* :func:`plot_clouds` -- ``numerics_2d.png``: sample clouds per level of one evaluated
  solve of each learned policy (one row per method), objective as background,
  constraint line in white;
* :func:`plot_curve` -- ``learning_curve.png``: REINFORCE learning curves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from alpmbd.adaptive.spaces import SPACE_LABELS
from alpmbd.experiments import common
from alpmbd.tasks import numeric2d


def plot_curve(rows: list[dict], path: str | Path) -> Path:
    """Learning curves: batch reward, expected ``T``, and the continuous parameters' modes; returns ``path``.

    ``rows`` are the learning-curve rows (``method``, ``train_seed``, ``update``,
    ``reward_mean``, ``T_expected``, ``mode_*``); methods are drawn in the order they first
    appear, each training seed as one line (the first one bold).
    """
    plt = common.pyplot()
    fig, axes = plt.subplots(1, 4, figsize=(17, 3.6))
    colors = {"alp": "tab:orange", "avp": "tab:blue"}
    for kind in dict.fromkeys(r["method"] for r in rows):
        seeds = sorted({r["train_seed"] for r in rows if r["method"] == kind})
        for j, seed in enumerate(seeds):
            rs = [r for r in rows if r["method"] == kind and r["train_seed"] == seed]
            u = [r["update"] for r in rs]
            kw = dict(color=colors[kind], lw=2.0 if j == 0 else 0.7, alpha=1.0 if j == 0 else 0.4)
            label = SPACE_LABELS[kind] if j == 0 else None
            axes[0].plot(u[1:], [r["reward_mean"] for r in rs[1:]], label=label, **kw)
            axes[1].plot(u, [r["T_expected"] for r in rs], label=label, **kw)
            if kind == "alp":
                axes[2].plot(u, [r["mode_sigma_max"] for r in rs], label=label, **kw)
            else:
                axes[3].plot(u, [r["mode_beta1"] for r in rs], label="beta1" if j == 0 else None, **kw)
                kw0 = dict(kw, ls="--")
                axes[3].plot(u, [r["mode_beta0"] for r in rs], label="beta0" if j == 0 else None, **kw0)
    axes[0].set_title("batch mean of r - w_T T / T_max")
    axes[1].set_title("E[T] under the policy")
    axes[2].set_title("ALP-MBD: sigma_max (policy mean)")
    axes[3].set_title("AVP-MBD: beta0, beta1 (policy mean)")
    axes[3].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("policy-gradient update")
        ax.legend(fontsize=8)
    fig.tight_layout()
    return common.save_figure(fig, path)


def plot_clouds(payload: dict, plot_data: dict, path: str | Path) -> Path:
    """Sample clouds per level, one row per method of ``payload["methods"]`` in its order; returns ``path``.

    ``plot_data[kind]`` holds one evaluated solve's per-level ``samples`` ``(C, N, 2)``,
    ``mean`` ``(C, 2)``, ``level`` and ``std`` ``(C,)``, and the ``final`` means of all
    evaluation seeds ``(S, 2)``; the objective is the background, the constraint line white.
    """
    plt = common.pyplot()
    X0, X1, J = numeric2d.objective_grid(201)
    opt = payload["optimum"]
    kinds = list(payload["methods"])
    cols = max(payload["methods"][k]["evaluation"]["T"] - 1 for k in kinds) + 1
    fig, axes = plt.subplots(2, cols, figsize=(3.3 * cols, 6.8), squeeze=False)
    line_x = np.linspace(-1, 1, 2)
    for row, kind in enumerate(kinds):
        rec = payload["methods"][kind]
        data = plot_data[kind]
        label = SPACE_LABELS[kind]
        T = rec["evaluation"]["T"]
        params = ", ".join(f"{k}={v:.3g}" for k, v in rec["learned"].items() if k != "T")
        for col in range(cols):
            ax = axes[row, col]
            ax.contourf(X0, X1, J, levels=30, cmap="viridis_r")
            ax.plot(line_x, 3 * line_x - 2, color="white", lw=1.5)
            ax.set_xlim(-1.06, 1.06)
            ax.set_ylim(-1.06, 1.06)
            ax.set_aspect("equal")
            ax.plot(*opt, marker="*", color="red", ms=10, mec="k", ls="none", zorder=4)
            ax.plot(*numeric2d.START, marker="o", color="white", ms=5, mec="k", ls="none")
            if col < T - 1:
                pts = data["samples"][col]
                color = "tab:orange" if kind == "alp" else "tab:cyan"
                ax.scatter(pts[:, 0], pts[:, 1], s=7, color=color, alpha=0.7, clip_on=False, zorder=3)
                ax.plot(*data["mean"][col], marker="x", color="k", ms=9, mew=2, ls="none", zorder=5)
                ax.set_title(f"{label}: level {int(data['level'][col])}, std {data['std'][col]:.2f}", fontsize=9)
            elif col == cols - 1:
                fin = data["final"]
                ax.scatter(fin[:, 0], fin[:, 1], s=8, color="red", alpha=0.5, clip_on=False, zorder=3)
                ev = rec["evaluation"]
                ax.set_title(
                    f"final means ({ev['eval_seeds']} seeds): success {ev['success_rate']:.0%}, "
                    f"feasible {ev['feasible_rate']:.0%}",
                    fontsize=8,
                )
            else:
                ax.cla()
                ax.axis("off")
                ax.text(
                    0.5,
                    0.5,
                    f"{label}: T = {T}\n(no level here)",
                    ha="center",
                    va="center",
                    fontsize=9,
                    transform=ax.transAxes,
                )
                continue
            if col == 0:
                ax.set_ylabel(f"{label}\nT={T}, {params}\nx1", fontsize=9)
            if row == 1:
                ax.set_xlabel("x0")
    fig.suptitle(
        "Sample clouds per level of one evaluated solve of each learned policy (x: weighted mean after the level, "
        "*: constrained optimum, o: start, white line: 3 x0 - x1 = 2, feasible below-right; samples on the box "
        "edge were clipped)",
        fontsize=10,
    )
    fig.tight_layout()
    return common.save_figure(fig, path)
