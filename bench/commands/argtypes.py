"""argparse value types shared by the commands: a bad value is argparse's one-line error, exit code 2."""

from __future__ import annotations

import argparse


def seed(text: str) -> int:
    """A random seed: an integer in [0, 2⁶⁴) (numpy's SeedSequence takes no negative seeds)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed must be an integer, got {text!r}") from None
    if not 0 <= v < 2**64:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2**64), got {v}")
    return v
