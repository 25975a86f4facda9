"""The README's API example runs and does what it says."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example_runs(capsys):
    code = re.search(r"```python\n(.*?)```", README.read_text(), re.S).group(1)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    result = namespace["result"]
    assert result.mean.shape == (20, 2)
    start = float(namespace["reward"](namespace["jnp"].zeros((1, 20, 2)))[0])
    assert float(result.info.final_reward) > 0.05 * start  # removes over 95% of the initial cost


def test_readme_gives_exactly_two_setup_commands():
    block = re.search(r"## Set up and run.*?```bash\n(.*?)```", README.read_text(), re.S).group(1)
    commands = [line.split("#")[0].strip() for line in block.splitlines() if line.strip()]
    assert commands == ["make demo", "make test"]


def test_readme_adaptive_example_runs():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    code = next(b for b in blocks if "AdaptiveController" in b)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    info, policy = namespace["info"], namespace["policy"]
    assert policy.space.T_min <= int(info.T) <= policy.space.T_max
    assert policy.space.sigma_low <= float(info.sigma_max) <= policy.space.sigma_high
    assert int(namespace["state"].t) == 5


def test_readme_guard_example_runs_after_the_adaptive_one():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    first = next(b for b in blocks if "AdaptiveController" in b)
    guarded = next(b for b in blocks if "mpc.Guard" in b)
    namespace: dict = {}
    exec(compile(first, "README.md", "exec"), namespace)
    exec(compile(guarded, "README.md", "exec"), namespace)
    ctrl, state, plan = namespace["ctrl"], namespace["state"], namespace["plan"]
    assert ctrl.guard == namespace["guard"] and ctrl.guard.T == 25
    import jax

    _, _, info = ctrl(jax.random.key(9), state, plan)
    assert int(info.extra_T) in (0, 25)
