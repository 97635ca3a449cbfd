"""A dict used as a cache of bounded size: the oldest entry goes first (insertion order)."""
from __future__ import annotations


def bounded_put(cache: dict, key, value, limit: int) -> None:
    """``cache[key] = value``, dropping the oldest entry beyond ``limit``."""
    if len(cache) >= limit:
        del cache[next(iter(cache))]
    cache[key] = value
