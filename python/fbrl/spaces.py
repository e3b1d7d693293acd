"""A minimal discrete space with Gymnasium's attribute names (no Gymnasium needed)."""

import numpy as np


class Discrete:
    """The integers 0 .. n-1 (Gymnasium's ``Discrete(n)``: ``n``, ``contains``, ``sample``)."""

    def __init__(self, n: int):
        import operator

        from ._fbrl import InvalidArgumentError

        try:
            n = operator.index(n)
        except TypeError:
            raise InvalidArgumentError(f"n: expected an integer, got {type(n).__name__}") from None
        if n < 0:
            raise InvalidArgumentError(f"n must be >= 0, got {n}")
        self.n = n

    def contains(self, x) -> bool:
        """True when ``x`` is an integer in [0, n)."""
        try:
            v = int(x)
        except (TypeError, ValueError):
            return False
        return v == x and 0 <= v < self.n

    __contains__ = contains

    def sample(self, rng: "np.random.Generator | None" = None) -> int:
        """A uniform element, drawn with ``rng`` (a numpy Generator; a fresh one when None)."""
        rng = rng if rng is not None else np.random.default_rng()
        return int(rng.integers(self.n))

    def __eq__(self, other) -> bool:
        return isinstance(other, Discrete) and other.n == self.n

    def __repr__(self) -> str:
        return f"Discrete({self.n})"
