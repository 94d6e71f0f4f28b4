"""The one table of episode seed ranges: demonstrations and evaluation never share a seed, so no evaluation trial
replays a training episode's randomised conditions (object poses, masses, sensor noise, the expert's variation).

    from taohil.seeds import DEMO, EVAL, seeds
    seeds(DEMO, 50)          # the first 50 demonstration seeds: 0..49
    seeds(EVAL, 30)          # the first 30 evaluation trials: 100000..100029

A seed is drawn per episode and used by the emulator (--seed) and by the expert / chunk source alike.
"""
from __future__ import annotations

DEMO = range(0, 10_000)          # make demos (tools/make_demos.py): ID and OOD demonstrations
EVAL = range(100_000, 200_000)   # tools/eval.py (issue 19): Table I-IV trials
RANGES = {"demo": DEMO, "eval": EVAL}


def seeds(which: range, n: int, first: int = 0) -> list[int]:
    """`n` consecutive seeds of a range, starting at its `first`-th; refuses to leave the range."""
    if n < 0 or first < 0 or first + n > len(which):
        raise ValueError(f"seeds {first}..{first + n - 1} leave the range {which.start}..{which.stop - 1}")
    return list(which[first:first + n])


def range_of(seed: int) -> str | None:
    """Which named range a seed belongs to ('demo', 'eval'), or None."""
    return next((name for name, r in RANGES.items() if seed in r), None)
