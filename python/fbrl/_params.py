"""Signatures and help of the functions that take ``fbrl run``'s parameters as keywords.

Generated at import from the runner's own parameter table (the one ``fbrl run --help`` prints):
each keyword with its default (the table's; a domain preset may replace it, see
``Domain.params``), its range or choices, and its help text. So ``inspect.signature`` and
``help()`` show what the command line shows.
"""

import inspect

from ._fbrl import experiments as _core

TABLE = _core.param_table()
_TYPES = {"int": int, "float": float, "bool": bool, "str": str}


def _range(row) -> str:
    if row["choices"]:
        return "one of " + ", ".join(row["choices"])
    if row["type"] in ("int", "float") and (row["min"] > -1e299 or row["max"] < 1e299):
        lo = "-inf" if row["min"] <= -1e299 else f"{row['min']:g}"
        hi = "inf" if row["max"] >= 1e299 else f"{row['max']:g}"
        return ("(" if row["min_open"] else "[") + f"{lo}, {hi}" + (")" if row["max_open"] else "]")
    return ""


def rows(groups, exclude=()):
    return [r for r in TABLE if r["group"] in groups and r["name"] not in exclude]


def describe(groups, exclude=()) -> str:
    """The keyword list of `groups` as text for a docstring."""
    lines = []
    for r in rows(groups, exclude):
        rng = _range(r)
        where = f" [{', '.join(r['domains'])}]" if r["domains"] else ""
        lines.append(f"    {r['name']}: {r['type']} = {r['default']!r}"
                     f"{'  ' + rng if rng else ''}{where}\n        {r['help']}")
    return "\n".join(lines)


def attach(fn, groups, exclude=(), leading=None):
    """Gives `fn` (whose parameters end in **params) a signature listing the keywords of
    `groups`, and appends their list to its docstring."""
    sig = inspect.signature(fn)
    params = [p for p in sig.parameters.values() if p.kind != p.VAR_KEYWORD]
    taken = {p.name for p in params}
    for r in rows(groups, exclude):
        if r["name"] in taken:
            continue
        params.append(inspect.Parameter(r["name"], inspect.Parameter.KEYWORD_ONLY,
                                        default=r["default"],
                                        annotation=_TYPES[r["type"]]))
    fn.__signature__ = sig.replace(parameters=params)
    fn.__doc__ = (fn.__doc__ or "") + "\n\n    Keyword parameters (the table of ``fbrl run " \
        "--help``; a domain's preset may replace a default):\n\n" + describe(groups, exclude) + "\n"
    return fn
