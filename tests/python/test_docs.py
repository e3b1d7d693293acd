"""The documentation runs as written: every code block of docs/python.md (in order, one
namespace) and of the README's Python part, and every example of examples/python (--help, and
a small run)."""

import os
import pathlib
import re
import subprocess
import sys

import pytest

import fbrl

SOURCE = pathlib.Path(__file__).resolve().parent.parent.parent
BLOCK = re.compile(r"^```python\n(.*?)^```", re.S | re.M)


def python_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(pathlib.Path(fbrl.__file__).resolve().parent.parent),
                                         env.get("PYTHONPATH", "")])
    env["MPLBACKEND"] = "Agg"
    return env


def scratch(tmp_path):
    """A folder that sees the repository's data folders (the paths the docs use) and nothing
    else of it: what the snippets write stays here."""
    for name in ("tests", "domains", "examples"):
        (tmp_path / name).symlink_to(SOURCE / name)
    return tmp_path


def run_blocks(blocks, tmp_path):
    code = "\n\n".join(blocks)
    p = subprocess.run([sys.executable, "-c", code], cwd=scratch(tmp_path), env=python_env(),
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, f"the blocks failed:\n{p.stderr[-3000:]}"


def test_docs_python_md_runs_as_written(tmp_path):
    blocks = BLOCK.findall((SOURCE / "docs" / "python.md").read_text())
    assert len(blocks) >= 5
    run_blocks(blocks, tmp_path)
    assert (tmp_path / "curve.png").stat().st_size > 0


def test_readme_python_part_runs_as_written(tmp_path):
    text = (SOURCE / "README.md").read_text()
    start = text.index("From Python")
    end = text.find("\n## ", start)
    blocks = BLOCK.findall(text[start:end if end >= 0 else None])
    assert blocks
    run_blocks(blocks, tmp_path)


EXAMPLES = sorted((SOURCE / "examples" / "python").glob("*.py"))
# Small settings of every example (a new example must be listed here: the test below fails).
SMALL = {
    "learn_factored_tiger.py": ["out", "--runs", "2", "--episodes", "4", "--particles", "20",
                                "--simulations", "30"],
    "tiger_beliefs.py": ["--episodes", "5", "--seeds", "1", "--particles", "20",
                         "--param", "simulations=30"],
    "own_factored_pomdp.py": ["out", "--runs", "1", "--episodes", "3", "--particles", "20",
                              "--simulations", "30"],
    "python_model_cost.py": ["--simulations", "50", "--repeats", "1", "--depth", "5"],
    "sysadmin_topology.py": None,  # needs a result folder: run on a hand-made one in
                                   # test_experiments.py
}


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_help_and_small_run(script, tmp_path):
    assert script.name in SMALL, f"add small settings of {script.name} to SMALL"
    p = subprocess.run([sys.executable, str(script), "--help"], cwd=tmp_path, env=python_env(),
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.startswith("usage:"), p.stderr
    assert list(tmp_path.iterdir()) == []  # --help wrote nothing
    if SMALL[script.name] is None:
        return
    p = subprocess.run([sys.executable, str(script), *SMALL[script.name]], cwd=tmp_path,
                       env=python_env(), capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.strip()


def test_tiger_beliefs_refuses_an_agent_without_a_model_belief(tmp_path):
    script = SOURCE / "examples" / "python" / "tiger_beliefs.py"
    p = subprocess.run([sys.executable, str(script), "--agent", "pomcp"], cwd=tmp_path,
                       env=python_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "invalid choice: 'pomcp'" in p.stderr
    assert "Traceback" not in p.stderr
