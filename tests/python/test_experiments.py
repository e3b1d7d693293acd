"""fbrl.experiments: the CLI's runner from Python, folders read back, plots."""

import json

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
    with pytest.raises(ValueError, match="--particles"):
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
