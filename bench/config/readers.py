"""Typed readers of TOML values with error messages that name the config file and the key."""

from __future__ import annotations

import math
from typing import Any

from handeye_bench.formulations.errors import HandEyeError


class Ctx:
    """Error messages that name the file and the key."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, msg: str):
        raise HandEyeError(f"{self.path}: {where}: {msg}" if where else f"{self.path}: {msg}")


# --- small typed readers -------------------------------------------------------------------------------

def named_tables(ctx: Ctx, doc: dict, key: str):
    """Yield ``(where, name, table)`` for each ``[[key]]`` table, in order, failing on a missing or
    non-array entry and on a duplicate name (checked as each table is reached, so errors keep file order)."""
    raw = doc.get(key)
    if raw is None:
        ctx.fail(key, f"no [[{key}]] defined: the matrix needs at least one")
    if not isinstance(raw, list):
        ctx.fail(key, f"must be an array of tables ([[{key}]])")
    seen: set[str] = set()
    for i, t in enumerate(raw):
        where = f"{key}[{i}]"
        t = table(ctx, where, t)
        name = string(ctx, f"{where}.name", t.get("name", f"{key}{i}"))
        where = f"{key}[{i}] {name!r}"
        if name in seen:
            ctx.fail(f"{where}.name", f"duplicate {key} name {name!r}")
        seen.add(name)
        yield where, name, t


def check_keys(ctx: Ctx, where: str, d: dict, allowed: set[str], what: str = "") -> None:
    for k in d:
        if k not in allowed:
            inside = f" in {what}" if what else ""
            ctx.fail(f"{where}.{k}" if where else k,
                     f"unknown key {k!r}{inside} (allowed: {', '.join(sorted(allowed))})")


def table(ctx: Ctx, where: str, v: Any) -> dict:
    if not isinstance(v, dict):
        ctx.fail(where, f"must be a table, got {type(v).__name__}")
    return v


def string(ctx: Ctx, where: str, v: Any) -> str:
    if not isinstance(v, str) or not v:
        ctx.fail(where, f"must be a non-empty string, got {v!r}")
    return v


def string_list(ctx: Ctx, where: str, v: Any) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        ctx.fail(where, f"must be a list of strings, got {v!r}")
    return list(v)


def boolean(ctx: Ctx, where: str, v: Any) -> bool:
    if not isinstance(v, bool):
        ctx.fail(where, f"must be true or false, got {v!r}")
    return v


def integer(ctx: Ctx, where: str, v: Any, lo: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        ctx.fail(where, f"must be an integer, got {v!r}")
    if lo is not None and v < lo:
        ctx.fail(where, f"must be >= {lo}, got {v}")
    return v


def number(ctx: Ctx, where: str, v: Any, positive: bool = False, lo: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        ctx.fail(where, f"must be a finite number, got {v!r}")
    if positive and v <= 0:
        ctx.fail(where, f"must be > 0, got {v}")
    if lo is not None and v < lo:
        ctx.fail(where, f"must be >= {lo}, got {v}")
    return float(v)


def choice(ctx: Ctx, where: str, v: Any, allowed: tuple[str, ...]) -> str:
    if v not in allowed:
        ctx.fail(where, f"{v!r} is not one of {', '.join(allowed)}")
    return v
