"""Every command the README shows is run: here with small sizes (the README's command with size flags appended,
which argparse lets override the README's own), or by another test named below, or by CI (``.ci/run``). A new
README command that is in neither table fails :func:`test_every_readme_command_is_run_somewhere`.

The smoke runs use the repository's scripts from a temporary working folder, so the files they write
(``runs/``, ``results/``) land there."""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"

QUICK_START = "python baselines/evaluate.py --env fpgym/PumaPolish-v0 --policy expert"
TRAIN = (
    "python train.py --env fpgym/PumaInsert-v1 --set wrist_sensor=True --expert expert-wrist --space task --seed 0"
    " --out runs/puma_insert"
)
SCORE_MODEL = "python baselines/learning_table.py runs/puma_insert"
EVALUATE = (
    "python baselines/evaluate.py --env fpgym/Irb140Polish-v0 --policy expert expert-scheduled --randomize test"
    " --episodes 5 --json results/irb_polish.json"
)

SMOKE: dict[str, list[str]] = {
    QUICK_START: [],  # one episode already; run with every extra blocked (the core install)
    TRAIN: [
        "--timesteps",
        "300",
        "--learning-starts",
        "100",
        "--eval-episodes",
        "1",
        "--eval-freq",
        "1000",
        "--checkpoint-freq",
        "1000",
        "--no-progress-bar",
    ],
    SCORE_MODEL: ["--episodes", "1", "--workers", "1"],
    EVALUATE: ["--episodes", "1"],
}
"""README command → the flags appended to run it small."""

COVERED: dict[str, str] = {
    "pip install .": "tests/project/test_readme_commands.py::test_the_quick_start_needs_only_the_core_install",
    'pip install ".[train,viz,dev,ray,offline,zoo,docs]"': ".ci/run",
    "MUJOCO_GL=egl pytest -q -n auto": ".ci/run",
    "python baselines/evaluate.py --protocol --workers 2": "tests/eval/test_benchmark.py::test_evaluate_protocol_cli",
    "python baselines/evaluate.py --headroom --workers 2": "tests/eval/test_benchmark.py::test_evaluate_headroom_cli_writes_its_report_between_the_markers",
    "python baselines/evaluate.py --env v0 --policy expert --episodes 20 --randomize none train test --backend ray": "tests/eval/test_scaleout.py::test_evaluate_cli_on_ray",
    "python baselines/collect_demos.py --env fpgym/PumaPolish-v0 --episodes 20 --path datasets": "tests/learn/test_datasets.py::test_scripts_collect_train_and_score",
    "python baselines/train_bc.py --env fpgym/PumaPolish-v0 --path datasets --out runs/bc/PumaPolish.npz": "tests/learn/test_datasets.py::test_scripts_collect_train_and_score",
    "python baselines/dagger.py --env fpgym/PumaInsert-v1 --teacher-run runs/puma_insert --rounds 3 --workers 2": "tests/learn/test_residual_imitation.py::test_dagger_teacher_run_cli_scores_the_clone_beside_the_teacher",
    "python -m rl_zoo3.train --algo sac --env fpgym/PumaPolish-v0 --gym-packages fpgym -n 5000 --num-threads 1": "tests/learn/test_zoo.py::test_plain_run_with_the_zoos_defaults",
    "python -m fpgym.tools.speed": "tests/tools/test_bench.py::test_bench_suite_reports_every_figure",
    "mkdocs build --strict": "tests/project/test_docs_site.py::test_the_site_builds_strictly",
}
"""README command → the test (``file::function``) or the CI script that runs it."""

NEEDS = {TRAIN: "stable_baselines3", SCORE_MODEL: "stable_baselines3"}
"""Smoke commands that need an extra's module (skipped, saying which, without it)."""

EXTRA_MODULES = (
    "torch",
    "stable_baselines3",
    "matplotlib",
    "rerun",
    "ray",
    "minari",
    "moviepy",
    "rl_zoo3",
    "tqdm",
    "rich",
    "tensorboard",
    "mkdocs",
    "pytest",
    "hypothesis",
)
"""What the extras install: none of it may be needed by the quick start."""


def readme_commands(text: str) -> list[str]:
    """The commands of the ``bash`` blocks of a Markdown text, one per line or per ``&&`` link of a line
    (continuations joined, comments and blank lines dropped), in order."""
    commands = []
    for block in re.findall(r"^```bash\n(.*?)^```", text, flags=re.S | re.M):
        for line in block.replace("\\\n", " ").splitlines():
            line = " ".join(line.split())
            if line and not line.startswith("#"):
                commands.extend(part.strip() for part in line.split(" && "))
    return commands


def test_readme_commands_are_parsed() -> None:
    text = (
        "x\n```bash\npip install . && python b.py\n# a comment\n\npython a.py --x 1 \\\n    --y 2\n```\n"
        "```python\nimport a\n```\n"
    )
    assert readme_commands(text) == ["pip install .", "python b.py", "python a.py --x 1 --y 2"]


def test_every_readme_command_is_run_somewhere() -> None:
    commands = readme_commands(README.read_text(encoding="utf-8"))
    assert QUICK_START in commands
    missing = [c for c in commands if c not in SMOKE and c not in COVERED]
    assert not missing, f"README commands without a smoke test (add them to SMOKE or COVERED): {missing}"
    stale = [c for c in [*SMOKE, *COVERED] if c not in commands]
    assert not stale, f"commands the README no longer shows: {stale}"


@pytest.mark.parametrize("command", list(COVERED), ids=[f"covered{k}" for k in range(len(COVERED))])
def test_the_named_runner_exists(command: str) -> None:
    where = COVERED[command]
    if where == ".ci/run":
        ci = re.sub(r"python -m pip install( -q)?", "pip install", (REPO / ".ci" / "run").read_text(encoding="utf-8"))
        assert command in ci, f".ci/run does not run {command!r}"
        return
    file, _, name = where.partition("::")
    assert re.search(rf"^def {name}\(", (REPO / file).read_text(encoding="utf-8"), re.M), f"no {where}"


def core_dependencies() -> list[str]:
    """The names of ``pyproject.toml``'s core dependencies."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    return [re.split(r"[<>=!~;\[ ]", dep, maxsplit=1)[0].lower() for dep in project["dependencies"]]


BLOCKER = """
import importlib.abc, runpy, sys
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {blocked!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}} (blocked: not in the core install)", name=name)
sys.meta_path.insert(0, Block())
try:
    import torch
except ModuleNotFoundError:
    pass
else:
    sys.exit("the blocker let torch through")
sys.argv = {argv!r}
runpy.run_path(sys.argv[0], run_name="__main__")
"""


def run(argv: list[str], cwd: Path, core_only: bool = False) -> subprocess.CompletedProcess:
    """A README command's argv from ``cwd``, the repository's scripts and ``fpgym`` (with every extra's module
    blocked if ``core_only``)."""
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]),
        "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"),
    }
    assert argv[0] == "python"
    args = argv[1:]
    if args[0] != "-m":
        args[0] = str(REPO / args[0])
    if core_only:
        args = ["-c", BLOCKER.format(blocked=set(EXTRA_MODULES), argv=args)]
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, timeout=600, cwd=str(cwd), env=env)


@pytest.mark.slow  # a fresh interpreter, as a user runs it
def test_the_quick_start_needs_only_the_core_install(tmp_path: Path) -> None:
    extras = [name for name in core_dependencies() if name.replace("-", "_") in EXTRA_MODULES]
    assert not extras, f"core dependencies that belong to an extra: {extras}"
    result = run(shlex.split(QUICK_START), tmp_path, core_only=True)
    assert result.returncode == 0, result.stderr[-3000:]
    row = next(line for line in result.stdout.splitlines() if line.startswith("| fpgym/PumaPolish-v0 | expert | 1 |"))
    assert row.rstrip().endswith("| 1 (1) |"), row  # the expert succeeds: mean (worst) success 1
    assert "(each cell: mean (worst) over the episodes;" in result.stdout  # the table says what its cells are


def test_the_core_blocker_blocks(tmp_path: Path) -> None:
    """The control: under the blocker, a script that needs an extra fails (so the quick start's pass means
    something)."""
    script = tmp_path / "needs_torch.py"
    script.write_text("import stable_baselines3\n", encoding="utf-8")
    result = run(["python", str(script)], tmp_path, core_only=True)
    assert result.returncode != 0
    assert "blocked: not in the core install" in result.stderr


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One working folder for the smoke runs (the model the residual run saves is scored there)."""
    return tmp_path_factory.mktemp("readme")


@pytest.fixture(scope="module")
def trained(workdir: Path) -> subprocess.CompletedProcess:
    """The README's training command, run small once in :func:`workdir`, whichever of its tests comes first."""
    pytest.importorskip(NEEDS[TRAIN], reason=f"{TRAIN!r} needs an extra ({NEEDS[TRAIN]})")
    return run([*shlex.split(TRAIN), *SMOKE[TRAIN]], workdir)


@pytest.mark.slow
@pytest.mark.parametrize("command", [c for c in SMOKE if c != QUICK_START], ids=["train", "score-model", "evaluate"])
def test_readme_command_runs_small(command: str, workdir: Path, request: pytest.FixtureRequest) -> None:
    if command in NEEDS:
        pytest.importorskip(NEEDS[command], reason=f"{command!r} needs an extra ({NEEDS[command]})")
    if command in (TRAIN, SCORE_MODEL):  # the model SCORE_MODEL scores is TRAIN's, in any test order
        result = request.getfixturevalue("trained")
        assert result.returncode == 0, result.stderr[-3000:]
    if command != TRAIN:
        result = run([*shlex.split(command), *SMOKE[command]], workdir)
    assert result.returncode == 0, result.stderr[-3000:]
    for word in shlex.split(command):
        if word.startswith(("runs/", "results/")) and not word.endswith(".zip"):
            assert (workdir / word).exists(), f"{command!r} wrote no {word}"


@pytest.mark.slow  # a fresh interpreter, as a user runs it
def test_the_readmes_python_runs(tmp_path: Path) -> None:
    """The README's ``python`` blocks, in order, as one program."""
    blocks = re.findall(r"^```python\n(.*?)^```", README.read_text(encoding="utf-8"), flags=re.S | re.M)
    assert blocks
    result = subprocess.run(
        [sys.executable, "-c", "\n".join(blocks)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=str(tmp_path),
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl"), "PYTHONPATH": str(REPO)},
    )
    assert result.returncode == 0, result.stderr[-3000:]
    assert result.stdout.split()[-1] == "True"  # the episode's scorecard: success
