"""Every binding checks its indices and shapes: out-of-range integers and mismatched objects give
fbrl.InvalidArgumentError, never a crash or an out-of-bounds read.

probe_bindings.py walks the package's own listing (so a new binding is probed without being
named here) and runs in a subprocess: a call that kills the interpreter is reported by name,
and the driver restarts after it so every call is still tried.
"""

import os
import pathlib
import subprocess
import sys

import pytest

import fbrl

HERE = pathlib.Path(__file__).resolve().parent


def run_probes(tmp_path):
    """{'crashes': [...], 'failures': [...], 'probes': n}."""
    crashes, failures = [], []
    start, total = 0, None
    env = dict(os.environ)
    # The package this test imported, wherever the probes run from.
    package_root = str(pathlib.Path(fbrl.__file__).resolve().parent.parent)
    env["PYTHONPATH"] = os.pathsep.join([package_root, env.get("PYTHONPATH", "")])
    for _ in range(200):  # restarts after crashes
        p = subprocess.run([sys.executable, str(HERE / "probe_bindings.py"), str(start),
                            str(tmp_path)], capture_output=True, text=True, env=env,
                           cwd=tmp_path, timeout=600)
        last = None
        for line in p.stdout.splitlines():
            if line.startswith("START "):
                _, i, _kind, what = line.split(" ", 3)
                last = (int(i), what)
            elif line.startswith("END "):
                _, i, verdict = line.split(" ", 2)
                if verdict != "ok":
                    failures.append(f"{last[1]}: {verdict}")
                last = None
            elif line.startswith("DONE "):
                total = int(line.split()[1])
        if total is not None and p.returncode == 0:
            break
        if last is None:
            raise AssertionError(f"the probe script failed (exit {p.returncode}): {p.stderr}")
        crashes.append(f"{last[1]}: the interpreter died (exit {p.returncode})")
        start = last[0] + 1
    return {"crashes": crashes, "failures": failures, "probes": total}


def test_every_binding_refuses_bad_indices_and_shapes(tmp_path):
    r = run_probes(tmp_path)
    problems = r["crashes"] + r["failures"]
    assert not problems, f"{len(problems)} of {r['probes']} probes failed:\n" + "\n".join(problems)
    assert r["probes"] > 300  # the listing was walked (every class and function)


# The calls of the report, each with the refusal it must give.
@pytest.mark.parametrize("call", [
    "bn.Structure([2, 2], [2, 2]).has_edge(0, 100000)",
    "bn.Structure([2, 2], [2, 2]).creates_cycle(100000, 3)",
    "bn.StructurePrior(2, 2).max_in_degree(10**8)",
    "bn.StructurePrior(2, 2).max_in_degree(-5)",
    "bn.StructurePrior(2, 2).edge_probability(10**6, 10**6)",
    "bn.toggle_proposal(bn.Structure([2, 2], [2, 2]), bn.StructurePrior(2, 2), 10**6)",
    "bn.propose_toggle(bn.Structure([2, 2, 2], [2]), bn.StructurePrior(2, 2), bn.Rng(1))",
    "bn.propose_reverse(bn.Structure([], [2, 2, 2]), bn.StructurePrior(0, 2), bn.Rng(1))",
    "bn.propose_reverse(bn.Structure([2, 2, 2], [2]), bn.StructurePrior(2, 2), bn.Rng(1))",
])
def test_reported_calls_raise(call):
    code = ("import fbrl, fbrl.bn as bn\n"
            "try:\n"
            f"    {call}\n"
            "    print('ACCEPTED')\n"
            "except fbrl.InvalidArgumentError as e:\n"
            "    print('REFUSED', e)\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(pathlib.Path(fbrl.__file__).resolve().parent.parent),
                                         env.get("PYTHONPATH", "")])
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=env)
    assert p.returncode == 0, f"{call}: the interpreter died (exit {p.returncode})"
    assert p.stdout.startswith("REFUSED"), f"{call}: {p.stdout}{p.stderr}"
