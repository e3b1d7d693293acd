"""The experiment runner of ``fbrl run``, its result folders, and plots.

``run(domain, agent, runs, episodes, out, **params)`` calls the runner the command line calls
(same parameters, parallel runs over ``threads`` threads, the progress line on stderr, the
folder written as runs finish, ``resume=True`` to continue one). ``load(folder)`` reads a folder
back: the configuration and a runs x episodes numpy array of returns. ``plot(folders)`` draws
learning curves with matplotlib.
"""

import dataclasses
import math
import os
from dataclasses import dataclass, field

import numpy as np

from . import _params
from ._fbrl import experiments as _core
from ._fbrl import InvalidArgumentError
from ._fbrl.experiments import run_seeds  # noqa: F401
from ._signature import wrap as _wrap

run_seeds = _wrap(run_seeds)

__all__ = ["Results", "load", "plot", "run", "run_seeds"]


def run(domain=None, agent=None, runs=None, episodes=None, out=None, threads: int = 0,
        resume: bool = False, progress: bool = True, shard=None, run_limit: int = 0,
        quiet: bool = False, max_total_episodes: float = 1e7, **params) -> dict:
    """Runs an experiment exactly as ``fbrl run`` does and writes it to the folder ``out``.

    Every option of ``fbrl run`` is a keyword: ``domain``, ``agent`` (a name or a model file,
    str or ``pathlib.Path``), ``runs``, ``episodes``, ``out``; ``threads`` (0: every core; the
    results do not depend on it), ``resume`` (continue ``out``; what is not given is taken from
    its config.json, as ``fbrl run --resume``), ``shard`` (``"i/N"`` or ``(i, N)``: only the runs
    with index % N == i - 1; default from SLURM_ARRAY_TASK_ID as the command line),
    ``run_limit`` (start at most this many runs now; 0: all), ``quiet`` (no progress line; as
    ``progress=False``), ``max_total_episodes``; and every parameter of the table below.
    Releases the GIL while the runs play. Returns a summary dict (``out``, ``runs_finished``,
    ``complete``, ``limited``, ``mean_return``, ``ci95``, ``closing_line``, ...). Raises
    fbrl.InvalidArgumentError with the runner's message (naming the keyword) before any run
    starts on bad input, fbrl.FileNotFoundError for a missing model or prior file.
    """
    if out is None:
        raise InvalidArgumentError("missing out (the output folder)")
    return _core.run("" if domain is None else os.fspath(domain),
                     "" if agent is None else str(agent), runs, episodes, out, threads,
                     resume, progress, shard, run_limit, quiet, max_total_episodes, params)


_params.attach(run, ("experiment", "domain", "belief", "reinvigoration", "planner"),
               exclude=("runs", "episodes"))


@dataclass
class Results:
    """An experiment folder read back by :func:`load`.

    ``returns[run, episode]`` and ``steps``, ``seconds_per_step``, ``reinvigorations``,
    ``belief_failures`` of the same shape; ``runs`` holds the run indices of the rows (the
    finished runs, ascending). ``config`` is config.json; ``params`` its ``experiment`` object;
    ``problems`` the run files that were left out, with the reason.
    """

    folder: str
    config: dict
    runs: np.ndarray
    returns: np.ndarray
    steps: np.ndarray
    seconds_per_step: np.ndarray
    reinvigorations: np.ndarray
    belief_failures: np.ndarray
    params: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)
    #: One entry per reinvigoration of the rows' runs (runs/run-<i>.reinvigorations.jsonl), as
    #: numpy arrays of equal length keyed by the file's scalar fields (``run``, ``episode``,
    #: ``step``, ``status``, ``chains``, ``graph_acceptance`` (NaN for null), ...).
    reinvigoration_records: dict = field(default_factory=dict)
    #: One entry per (reinvigoration, action, learned node, candidate parent): ``record`` (its
    #: index in reinvigoration_records), ``run``, ``episode``, ``step``, ``action``, ``node``,
    #: ``parent`` (names) and ``probability`` (the particles' edge posterior).
    reinvigoration_edges: dict = field(default_factory=dict)

    def reinvigoration_frame(self, edges: bool = False):
        """reinvigoration_records (or, with ``edges``, reinvigoration_edges) as a pandas
        DataFrame (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.reinvigoration_edges if edges else self.reinvigoration_records)

    @property
    def label(self) -> str:
        """'<domain> / <agent>' of the experiment."""
        return f"{self.params.get('domain', '?')} / {self.params.get('agent', '?')}"

    def mean_curve(self) -> "tuple[np.ndarray, np.ndarray, np.ndarray]":
        """Per episode: the mean return over runs and its 95% Student-t interval (low, high).

        With one run the interval is NaN (as summary.csv).
        """
        n = self.returns.shape[0]
        mean = self.returns.mean(axis=0)
        if n < 2:
            nan = np.full_like(mean, np.nan)
            return mean, nan, nan
        se = self.returns.std(axis=0, ddof=1) / math.sqrt(n)
        t = _t_quantile_975(n - 1)
        return mean, mean - t * se, mean + t * se


def _t_quantile_975(dof: int) -> float:
    """The 97.5% quantile of Student's t with ``dof`` degrees of freedom (bisection on the CDF,
    computed with the regularized incomplete beta function's continued fraction)."""

    def betacf(a, b, x):
        qab, qap, qam = a + b, a + 1.0, a - 1.0
        c, d = 1.0, 1.0 - qab * x / qap
        d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
        h = d
        for m in range(1, 300):
            m2 = 2 * m
            aa = m * (b - m) * x / ((qam + m2) * (a + m2))
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
            c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-300 else 1e-300
            h *= d * c
            aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
            d = 1.0 + aa * d
            d = 1.0 / (d if abs(d) > 1e-300 else 1e-300)
            c = 1.0 + aa / c if abs(1.0 + aa / c) > 1e-300 else 1e-300
            delta = d * c
            h *= delta
            if abs(delta - 1.0) < 1e-15:
                break
        return h

    def ibeta(a, b, x):
        if x <= 0.0:
            return 0.0
        if x >= 1.0:
            return 1.0
        lbeta = math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b)
        front = math.exp(lbeta + a * math.log(x) + b * math.log(1.0 - x))
        if x < (a + 1.0) / (a + b + 2.0):
            return front * betacf(a, b, x) / a
        return 1.0 - front * betacf(b, a, 1.0 - x) / b

    def cdf(t):
        x = dof / (dof + t * t)
        tail = 0.5 * ibeta(dof / 2.0, 0.5, x)
        return 1.0 - tail if t > 0 else tail

    lo, hi = 0.0, 1000.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < 0.975:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def load(folder) -> Results:
    """Reads an experiment folder written by ``fbrl run`` or :func:`run`, with the runner's own
    readers (the checks ``--resume`` makes).

    Every finished run under ``folder/runs/`` becomes a row (ascending run index); a run file
    that does not parse or does not match the configuration is left out and named in
    ``problems`` (the runner would compute that run again). Raises fbrl.FileNotFoundError when
    the folder holds no config.json and fbrl.ParseError when config.json is malformed.
    """
    d = _core.load(os.fspath(folder))
    records, edges = _reinvigorations(os.fspath(folder), [int(r) for r in d["runs"]])
    return Results(reinvigoration_records=records, reinvigoration_edges=edges,folder=os.fspath(folder), config=d["config"], runs=d["runs"],
                   returns=d["returns"], steps=d["steps"],
                   seconds_per_step=d["seconds_per_step"],
                   reinvigorations=d["reinvigorations"], belief_failures=d["belief_failures"],
                   params=d["config"].get("experiment", {}), problems=list(d["problems"]))


def _reinvigorations(folder, runs):
    """The reinvigoration records of `runs` (their run files) as columns of numpy arrays."""
    import json

    rows = []
    for run in runs:
        path = os.path.join(folder, "runs", f"run-{run:06d}.reinvigorations.jsonl")
        if not os.path.exists(path):
            continue
        with open(path) as f:
            rows += [json.loads(line) for line in f if line.strip()]
    scalars = []
    for r in rows:
        for k, v in r.items():
            if k != "nodes" and k not in scalars:
                scalars.append(k)

    def column(values):
        if all(isinstance(v, str) for v in values):
            return np.array(values, dtype=object)
        if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
            return np.array(values, dtype=np.int64)
        return np.array([np.nan if v is None else float(v) for v in values])

    records = {k: column([r.get(k) for r in rows]) for k in scalars}
    edges = {k: [] for k in ("record", "run", "episode", "step", "action", "node", "parent",
                             "probability")}
    for i, r in enumerate(rows):
        for n in r.get("nodes", []):
            for parent, p in zip(n["candidates"], n["edge_probability"]):
                for k, v in (("record", i), ("run", r["run"]), ("episode", r["episode"]),
                             ("step", r["step"]), ("action", n["action"]), ("node", n["node"]),
                             ("parent", parent), ("probability", p)):
                    edges[k].append(v)
    edges = {k: (np.array(v, dtype=object) if k in ("node", "parent") else
                 np.array(v, dtype=float if k == "probability" else np.int64))
             for k, v in edges.items()}
    return records, edges


def plot(folders, ax=None, labels=None, window: int = 1, band: bool = True, output=None):
    """Learning curves of experiment folders: mean return per episode with its 95% interval.

    ``folders``: one folder or several (a :class:`Results` works too). ``window`` > 1 smooths
    each run's returns with a trailing moving average first. ``output``: a file to save the
    figure to (any format matplotlib writes). Returns the matplotlib Axes.
    """
    import matplotlib

    if ax is None and output is not None:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if isinstance(folders, (str, os.PathLike, Results)):
        folders = [folders]
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    for i, folder in enumerate(folders):
        res = folder if isinstance(folder, Results) else load(folder)
        r = res.returns
        if window > 1 and r.shape[1] >= window:
            kernel = np.ones(window) / window
            r = np.array([np.convolve(row, kernel, mode="valid") for row in r])
        smoothed = dataclasses.replace(res, returns=r)
        mean, low, high = smoothed.mean_curve()
        x = np.arange(len(mean)) + (window if window > 1 and r.shape[1] != res.returns.shape[1]
                                    else 1)
        label = labels[i] if labels is not None else res.label
        (line,) = ax.plot(x, mean, label=label)
        if band and not np.all(np.isnan(low)):
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("episode")
    ax.set_ylabel("discounted return" + (f" ({window}-episode mean)" if window > 1 else ""))
    ax.legend()
    if output is not None:
        ax.figure.savefig(os.fspath(output), bbox_inches="tight")
    return ax
