"""inspect.signature for the compiled functions: pybind11 writes each function's signature as
the first line of its docstring ("name(a: int, b: str = 'x') -> R"); the extension adds the
text-signature line inspect reads where the defaults are literals (module.cpp), and `wrap`
falls back to a thin Python wrapper carrying that line's signature only where it could not."""

import ast
import functools
import inspect
import re

_LINE = re.compile(r"^(\w+)\((.*)\) -> ")


def _split(text):
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    if cur.strip():
        out.append(cur.strip())
    return out


def signature_of(fn):
    """The signature in `fn`'s docstring, or None (an overloaded function has several)."""
    first = (fn.__doc__ or "").splitlines()[0] if fn.__doc__ else ""
    m = _LINE.match(first)
    if not m:
        return None
    params, kind = [], inspect.Parameter.POSITIONAL_OR_KEYWORD
    for item in _split(m.group(2)):
        if item == "*":
            kind = inspect.Parameter.KEYWORD_ONLY
            continue
        name, _, rest = item.partition(":")
        annotation, _, default = rest.partition("=")
        value = inspect.Parameter.empty
        if default.strip():
            try:
                value = ast.literal_eval(default.strip())
            except (ValueError, SyntaxError):
                value = default.strip()
        params.append(inspect.Parameter(name.strip(), kind, default=value,
                                        annotation=annotation.strip() or inspect.Parameter.empty))
    return inspect.Signature(params)


def wrap(fn):
    """`fn` with an inspectable signature: `fn` itself when inspect reads one already (the
    extension writes it into the docstring where the defaults allow), else a thin wrapper
    carrying the signature of its docstring's first line (unchanged when that has none)."""
    try:
        inspect.signature(fn)
        return fn
    except (ValueError, TypeError):
        pass
    sig = signature_of(fn)
    if sig is None:
        return fn

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        return fn(*args, **kwargs)

    wrapper.__signature__ = sig  # inspect stops here rather than at the builtin (__wrapped__)
    return wrapper
