"""Observation and action spaces: ``gymnasium.spaces.Box`` where gymnasium is
importable, otherwise :class:`Box`, a descriptor with the same attributes
(``shape``, ``dtype``, ``low``, ``high``) and methods (``sample``,
``contains``, ``seed``) that navsafe uses."""

import numpy as np

try:  # pragma: no cover - gymnasium is not packaged by Debian 12
    import gymnasium as _gym
except ImportError:  # the fallback below
    _gym = None

HAVE_GYMNASIUM = _gym is not None


class Box:
    """A box in R^shape (gymnasium.spaces.Box's interface, without gymnasium).

    ``sample()`` draws uniformly where both bounds are finite, from a
    normal where both are infinite and from a shifted exponential where one
    is, as gymnasium does.
    """

    def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
        self.dtype = np.dtype(dtype)
        if shape is None:
            shape = np.shape(low) if np.ndim(low) else np.shape(high)
        self.shape = tuple(int(s) for s in shape)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()
        if np.any(self.low > self.high):
            raise ValueError("Box: low > high somewhere")
        self._rng = np.random.default_rng(seed)

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]

    @property
    def np_random(self):
        return self._rng

    def sample(self):
        lo = self.low.astype(np.float64)
        hi = self.high.astype(np.float64)
        lo_b, hi_b = np.isfinite(lo), np.isfinite(hi)
        out = np.empty(self.shape, dtype=np.float64)
        both = lo_b & hi_b
        out[both] = self._rng.uniform(lo[both], hi[both])
        none = ~lo_b & ~hi_b
        out[none] = self._rng.normal(size=int(none.sum()))
        low_only = lo_b & ~hi_b
        out[low_only] = lo[low_only] + self._rng.exponential(size=int(low_only.sum()))
        high_only = ~lo_b & hi_b
        out[high_only] = hi[high_only] - self._rng.exponential(size=int(high_only.sum()))
        return out.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return bool(
            x.shape == self.shape
            and np.can_cast(x.dtype, self.dtype, casting="same_kind")
            and np.all(x >= self.low)
            and np.all(x <= self.high)
        )

    __contains__ = contains

    def __repr__(self):
        return f"Box(shape={self.shape}, dtype={self.dtype})"


def make_box(low, high, dtype=np.float32, seed=None):
    """A Box of `low`/`high`'s shape: gymnasium's where importable."""
    if _gym is not None:  # pragma: no cover
        return _gym.spaces.Box(low=low, high=high, dtype=dtype, seed=seed)
    return Box(low, high, dtype=dtype, seed=seed)
