"""fbrl.experiments: the CLI's runner from Python, folders read back, plots."""

import json
import subprocess
import sys

import numpy as np
import pytest

import fbrl
import fbrl.experiments as experiments

ARGS = dict(seed=99, tiger_features=1, horizon=8, particles=30, simulations=30)


def test_run_equals_cli_and_load(cli, tmp_path, capfd):
    out = tmp_path / "py"
    summary = experiments.run("factored-tiger", "fba-pomcp", 3, 4, out, threads=2, **ARGS)
    assert summary["runs_finished"] == 3 and summary["complete"]
    cli_out = tmp_path / "cli"
    cli("run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--runs", 3, "--episodes", 4,
        "--seed", 99, "--tiger-features", 1, "--horizon", 8, "--particles", 30, "--simulations", 30,
        "--threads", 1, "--quiet", "--out", cli_out)
    a, b = experiments.load(out), experiments.load(cli_out)
    assert a.returns.shape == (3, 4) and a.returns.tolist() == b.returns.tolist()
    assert a.params == b.params and a.params["particles"] == 30
    assert a.steps.shape == (3, 4) and np.all(a.steps >= 1)
    assert a.seconds_per_step.shape == (3, 4) and np.all(a.seconds_per_step >= 0)
    assert a.runs.tolist() == [0, 1, 2]
    assert summary["mean_return"] == pytest.approx(a.returns.mean(axis=1).mean(), rel=1e-12)
    mean, low, high = a.mean_curve()
    assert np.all(low <= mean) and np.all(mean <= high)


def test_run_refuses_bad_input_before_running(tmp_path):
    with pytest.raises(ValueError, match="^particles: must be in"):
        experiments.run("factored-tiger", "fba-pomcp", 1, 1, tmp_path / "x", particles=-1)
    out = tmp_path / "twice"
    experiments.run("tiger", "random", 1, 2, out, progress=False)
    with pytest.raises(ValueError, match="already holds an experiment"):
        experiments.run("tiger", "random", 1, 2, out, progress=False)
    with pytest.raises(FileNotFoundError):
        experiments.load(tmp_path / "nothing")


def test_t_quantile():
    # Student t 97.5% quantiles (tables): dof 1 -> 12.706, 2 -> 4.303, 29 -> 2.045
    assert experiments._t_quantile_975(1) == pytest.approx(12.7062, abs=1e-3)
    assert experiments._t_quantile_975(2) == pytest.approx(4.3027, abs=1e-3)
    assert experiments._t_quantile_975(29) == pytest.approx(2.0452, abs=1e-3)


def test_plot_writes_a_figure(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "exp"
    experiments.run("tiger", "random", 3, 5, out, progress=False)
    png = tmp_path / "curve.png"
    ax = experiments.plot([out], output=png, window=2)
    assert png.stat().st_size > 1000
    assert len(ax.lines) == 1 and ax.get_xlabel() == "episode"


def test_run_seeds_are_the_runners():
    a = experiments.run_seeds(1, 0)
    assert a != experiments.run_seeds(1, 1) and a != experiments.run_seeds(2, 0)
    assert len(a) == 2 and a[0] != a[1]
    with pytest.raises(ValueError):
        experiments.run_seeds(1, -1)


def test_load_leaves_out_a_broken_run_file(tmp_path):
    out = tmp_path / "broken"
    experiments.run("tiger", "random", 3, 2, out, progress=False)
    (out / "runs" / "run-000001.jsonl").write_text("{not json\n")
    res = experiments.load(out)
    assert res.runs.tolist() == [0, 2] and res.returns.shape == (2, 2)
    assert len(res.problems) == 1 and "run-000001.jsonl" in res.problems[0]
    (out / "config.json").write_text("[]")
    with pytest.raises(fbrl.ParseError, match="config.json: not a JSON object"):
        experiments.load(out)


def _topology_script(source_dir, *args):
    script = source_dir / "examples" / "python" / "sysadmin_topology.py"
    p = subprocess.run([sys.executable, str(script), *map(str, args)], capture_output=True,
                       text=True, check=True)
    return p.stdout.splitlines()


def test_sysadmin_topology_example_on_a_hand_made_record(source_dir, tmp_path):
    # Three machines on a ring: the true parents of m1' are {m1, m0}, of m2' {m2, m1}.
    node1 = {"node": "m1'", "candidates": ["m0", "m2"], "edge_probability": [0.8, 0.3],
             "parent_sets": [{"parents": ["m0", "m1"], "share": 0.7},
                             {"parents": ["m1", "m2"], "share": 0.2},
                             {"parents": ["m0", "m1", "m2"], "share": 0.1}]}
    node2 = {"node": "m2'", "candidates": ["m0", "m1"], "edge_probability": [0.5, 0.5],
             "parent_sets": [{"parents": ["m0", "m2"], "share": 0.5},
                             {"parents": ["m1", "m2"], "share": 0.5}]}
    record = {"run": 0, "episode": 0, "step": 1, "status": "ok", "nodes": [node1, node2]}
    (tmp_path / "reinvigorations.jsonl").write_text(json.dumps(record) + "\n")
    rows = _topology_script(source_dir, tmp_path, "--machines", 3, "--episodes", "1")
    # True edge (0.8 + 0.5) / 2, other edges (0.3 + 0.5) / 2, exact set (0.7 + 0.5) / 2, and the
    # most common set is the truth for m1' only.
    assert rows[-1] == "| 1 | 1 | 0.650 ± 0.000 | 0.400 ± 0.000 | 0.600 | 0.500 |"


def test_sysadmin_topology_example_reads_a_real_run(cli, source_dir, tmp_path):
    out = tmp_path / "sa"
    cli("run", "--domain", "sysadmin", "--sa-machines", 3, "--agent", "fba-pomcp", "--runs", 1,
        "--episodes", 2, "--horizon", 6, "--particles", 20, "--simulations", 10, "--threshold", -1,
        "--threads", 1, "--quiet", "--out", out)
    rows = _topology_script(source_dir, out, "--machines", 3, "--episodes", "1,2")
    assert len(rows) == 4 and rows[-1].startswith("| 2 | 1 | ")
    true_edge = float(rows[-1].split("|")[3].split("±")[0])
    assert 0.0 <= true_edge <= 1.0


def _tiger_beliefs(source_dir):
    import importlib.util
    path = source_dir / "examples" / "python" / "tiger_beliefs.py"
    spec = importlib.util.spec_from_file_location("tiger_beliefs", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class _Particles:
    """A stand-in agent: fixed weights and hear CPTs (node ids as Factored Tiger's, n = 2)."""

    def __init__(self, weights, cpts):
        self._w, self._cpts = np.asarray(weights), cpts
        self.num_particles = len(weights)

    def weights(self):
        return self._w

    def expected_cpt(self, i, action, node):
        assert action == 2 and node == 4
        return self._cpts[i]


def test_tiger_beliefs_example_reads_the_listening_model(source_dir):
    tb = _tiger_beliefs(source_dir)
    # n = 2: tiger' is node 2, f1' node 3. Particle 0 reads the tiger only: accuracy
    # (0.9 + 0.8) / 2. Particle 1 reads f1' and the tiger, in that order (axes f1, tiger, hear):
    # with f1 = 0 the rows say 0.7 and 0.6, with f1 = 1 0.5 and 1.0, so (0.6 + 0.8) / 2 = 0.7.
    # Particle 2 reads f1' alone and does not count for the accuracy. Three parent sets.
    p0 = ([2], [[0.9, 0.1], [0.2, 0.8]])
    p1 = ([3, 2], [[[0.7, 0.3], [0.4, 0.6]], [[0.5, 0.5], [0.0, 1.0]]])
    p2 = ([3], [[0.5, 0.5], [0.5, 0.5]])
    share, parents, sets, accuracy = tb.listening_summary(
        _Particles([0.2, 0.3, 0.5], [p0, p1, p2]), 2)
    assert share == pytest.approx(0.5) and sets == 3
    assert parents == pytest.approx(0.2 * 1 + 0.3 * 2 + 0.5 * 1)
    assert accuracy == pytest.approx((0.2 * 0.85 + 0.3 * 0.7) / 0.5)


def test_tiger_beliefs_example_plays_an_agent(source_dir):
    tb = _tiger_beliefs(source_dir)
    # Knows structure holds the true graph: hear reads the tiger alone in every particle.
    summaries, openings, returns = tb.play("knows-structure", 4, 1, {"simulations": 30}, blocks=2)
    assert [s[0] for s in summaries] == [2, 4] and len(returns) == 4
    assert [s[-1] for s in summaries] == pytest.approx([returns[:2].mean(), returns[2:].mean()])
    for _, share, parents, sets, accuracy, block_return in summaries:
        assert share == pytest.approx(1.0) and parents == pytest.approx(1.0) and sets == 1
        assert 0.0 < accuracy < 1.0
    assert 1 <= len(openings) <= 4
    assert np.all((openings[:, 1] >= 0.0) & (openings[:, 1] <= 1.0 + 1e-12))
    assert set(openings[:, 2]) <= {0.0, 1.0}


def test_run_takes_every_execution_option_of_the_cli(tmp_path, cli, capfd):
    args = dict(seed=5, tiger_features=1, horizon=6, particles=20, simulations=20)
    out = tmp_path / "py"
    s = experiments.run("factored-tiger", "fba-pomcp", 4, 2, out, threads=1, shard="2/2",
                        run_limit=1, quiet=True, **args)
    assert capfd.readouterr().err == ""  # quiet: no progress line
    assert s["limited"] and s["runs_finished"] == 1 and s["shard"] == (2, 2)
    # resume takes the rest from config.json, as `fbrl run --resume`.
    s = experiments.run(out=out, resume=True, threads=1, quiet=True)
    assert s["complete"] and s["runs_finished"] == 2
    cli("run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--runs", 4, "--episodes", 2,
        "--seed", 5, "--tiger-features", 1, "--horizon", 6, "--particles", 20,
        "--simulations", 20, "--threads", 1, "--shard", "2/2", "--quiet",
        "--out", tmp_path / "cli")
    a, b = experiments.load(out), experiments.load(tmp_path / "cli")
    assert a.runs.tolist() == b.runs.tolist() == [1, 3]
    assert a.returns.tolist() == b.returns.tolist()
    with pytest.raises(fbrl.InvalidArgumentError, match="^run_limit must be >= 0"):
        experiments.run("tiger", "random", 1, 1, tmp_path / "x", run_limit=-1)
    with pytest.raises(fbrl.InvalidArgumentError, match="^runs: expected an integer"):
        experiments.run("tiger", "random", 1.0, 1, tmp_path / "x")
    with pytest.raises(FileNotFoundError):
        experiments.run(tmp_path / "missing.pomdpx", "pomcp", 1, 1, tmp_path / "x")


def test_reinvigoration_records_as_arrays(tmp_path, cli):
    out = tmp_path / "rv"
    cli("run", "--domain", "factored-tiger", "--agent", "fba-pomcp", "--runs", 2, "--episodes", 3,
        "--tiger-features", 1, "--particles", 20, "--simulations", 20, "--threshold", -0.5,
        "--quiet", "--threads", 1, "--out", out)
    res = experiments.load(out)
    lines = [json.loads(x) for x in (out / "reinvigorations.jsonl").read_text().splitlines()]
    rec = res.reinvigoration_records
    assert len(lines) > 0 and len(rec["run"]) == len(lines)
    assert rec["run"].dtype == np.int64 and rec["status"].dtype == object
    # The counts per episode agree with the records.
    for run in (0, 1):
        for e in range(3):
            n = int(np.sum((rec["run"] == run) & (rec["episode"] == e)))
            assert res.reinvigorations[run, e] == n
    edges = res.reinvigoration_edges
    want = [(r["run"], n["node"], c, p) for r in lines for n in r["nodes"]
            for c, p in zip(n["candidates"], n["edge_probability"])]
    got = list(zip(edges["run"].tolist(), edges["node"].tolist(), edges["parent"].tolist(),
                   edges["probability"].tolist()))
    assert sorted(got) == sorted(want)
