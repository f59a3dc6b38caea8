"""``[[study]]`` tables: methods, backends, profiles and the method options of one study."""

from __future__ import annotations

import fnmatch

from handeye_bench.bench.availability import unavailable_note
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.solvers.base import PROFILES

from handeye_bench import solvers as solver_pkg
from handeye_bench.certify import certifiable
from handeye_bench.methods import METHODS, from_study

from .kinds import KINDS, implied_kind
from .model import Study
from .readers import Ctx, boolean, check_keys, integer, number, string_list, table

STUDY_KEYS = {"name", "kind", "scenarios", "methods", "solvers", "profiles", "repeats", "time_limit", "options",
              "formulation", "min_kappa", "skip_unavailable", "certify", "sweep"}
#: Test hooks (see the package docstring); ``debug-sleep`` takes ``options.seconds``.
DEBUG_METHODS = ("debug-hang", "debug-crash", "debug-raise", "debug-sleep")


def _skip_or_fail(ctx: Ctx, where: str, skip: bool, skipped: list[str], note: str, error: str) -> None:
    """An unavailable method or solver: noted in ``skipped`` with ``skip_unavailable``, else an error."""
    if not skip:
        ctx.fail(where, f"{error}; set skip_unavailable = true to skip it")
    skipped.append(note)


def study(ctx: Ctx, where: str, name: str, st: dict, scenarios: dict, repeats: int, time_limit: float,
           debug: bool, skipped: list[str]) -> Study:
    check_keys(ctx, where, st, STUDY_KEYS)
    kind = st.get("kind", implied_kind(name))
    if kind not in KINDS:
        ctx.fail(f"{where}.kind", f"unknown study kind {kind!r} (known: {', '.join(KINDS)})")
    scen = string_list(ctx, f"{where}.scenarios", st.get("scenarios", [k for k in scenarios]))
    for s in scen:
        if s not in scenarios:
            ctx.fail(f"{where}.scenarios", f"unknown scenario {s!r} (defined: {', '.join(scenarios)})")
    scen = [s for s in scen if scenarios[s] is not None]
    if "methods" not in st:
        ctx.fail(f"{where}.methods", "missing: list the methods to run")
    methods = string_list(ctx, f"{where}.methods", st["methods"])
    if not methods:
        ctx.fail(f"{where}.methods", "empty list")
    skip = boolean(ctx, f"{where}.skip_unavailable", st.get("skip_unavailable", False))
    kept_methods = []
    for m in methods:
        if m in DEBUG_METHODS:
            if not debug:
                ctx.fail(f"{where}.methods", f"unknown method {m!r} (known: {', '.join(METHODS)})")
            kept_methods.append(m)
            continue
        if m not in METHODS:
            ctx.fail(f"{where}.methods", f"unknown method {m!r} (known: {', '.join(METHODS)})")
        if not METHODS[m].available():
            _skip_or_fail(ctx, f"{where}.methods", skip, skipped,
                          f"study {name!r}: method {m!r} unavailable (missing optional dependency)",
                          f"method {m!r} is not available here (missing optional dependency)")
            continue
        kept_methods.append(m)
    if len(set(methods)) != len(methods):
        ctx.fail(f"{where}.methods", "duplicate method")
    solv = None
    if "solvers" in st:
        solv = string_list(ctx, f"{where}.solvers", st["solvers"])
        if not solv:
            ctx.fail(f"{where}.solvers", "empty list")
        kept = []
        for s in solver_names(ctx, f"{where}.solvers", solv):
            why = solver_pkg.backend(s).nondeterministic if s not in solv else ""
            if why:  # from a glob: a study's results must be the same bits on every run
                globs = ", ".join(p for p in solv if p != s and fnmatch.fnmatch(s, p))
                skipped.append(f"study {name!r}: solver {s!r} left out of {globs}: {why}")
                continue
            if not solver_pkg.is_available(s):
                why = unavailable_note(s)  # "not installed", or e.g. "not available: no MOSEK licence"
                _skip_or_fail(ctx, f"{where}.solvers", skip, skipped, f"study {name!r}: solver {s!r} {why}",
                              f"solver {s!r} is {why}")
                continue
            kept.append(s)
        solv = tuple(kept)
    profiles = string_list(ctx, f"{where}.profiles", st.get("profiles", ["default"]))
    for p in profiles:
        if p not in PROFILES:
            ctx.fail(f"{where}.profiles", f"unknown profile {p!r} (known: {', '.join(PROFILES)})")
    rep = integer(ctx, f"{where}.repeats", st.get("repeats", repeats), lo=1)
    tl = number(ctx, f"{where}.time_limit", st.get("time_limit", time_limit), positive=True)
    opts = table(ctx, f"{where}.options", st.get("options", {}))
    form = table(ctx, f"{where}.formulation", st.get("formulation", {}))
    sweep = _sweep(ctx, where, st.get("sweep"), opts)
    if kind == "coverage":  # runs no tasks: bench.coverage calibrates with the bootstrap (its own options)
        _check_coverage(ctx, where, opts, [scenarios[s] for s in scen])
    for m in kept_methods if kind != "coverage" else ():
        for variant in ([opts] if sweep is None else [{**opts, sweep[0]: v} for v in sweep[1]]):
            _check_options(ctx, where, m, variant, form, tl)
    mk = number(ctx, f"{where}.min_kappa", st.get("min_kappa", 0.05), lo=0.0)
    certify = boolean(ctx, f"{where}.certify", st.get("certify", False))
    if certify:
        if not any(m in certifiable() for m in kept_methods):
            ctx.fail(f"{where}.certify", f"no method of this study can be certified (certifiable: "
                                         f"{', '.join(certifiable())}; sdp-* methods always certify)")
    return Study(name, tuple(scen), tuple(kept_methods), solv, tuple(profiles), rep, tl, dict(opts),
                 dict(form), mk, skip, certify, sweep, kind)


def _sweep(ctx: Ctx, where: str, raw, opts: dict) -> tuple[str, tuple[float, ...]] | None:
    """``sweep = { option = [values] }``: one method option run once per value (numbers)."""
    if raw is None:
        return None
    sw = table(ctx, f"{where}.sweep", raw)
    if len(sw) != 1:
        ctx.fail(f"{where}.sweep", "sweep exactly one option: sweep = { name = [values] }")
    (name, values), = sw.items()
    if name in opts:
        ctx.fail(f"{where}.sweep.{name}", "also set in options; sweep it or set it, not both")
    if not isinstance(values, list) or not values:
        ctx.fail(f"{where}.sweep.{name}", "give a non-empty list of values")
    vals = tuple(number(ctx, f"{where}.sweep.{name}[{k}]", v) for k, v in enumerate(values))
    if len(set(vals)) != len(vals):
        ctx.fail(f"{where}.sweep.{name}", "duplicate values")
    return name, vals


#: Options of a study of kind ``coverage`` (bench.coverage.CoverageSpec): name -> smallest value.
COVERAGE_OPTIONS = {"resamples": 2, "seed": 0, "bootstrap_seed": 0, "kinhec_per_track": 1}


def _check_coverage(ctx: Ctx, where: str, opts: dict, scens: list) -> None:
    """A coverage study: integer options of :data:`COVERAGE_OPTIONS` only, synthetic scenarios only."""
    for k, v in opts.items():
        if k not in COVERAGE_OPTIONS:
            ctx.fail(f"{where}.options.{k}", f"option {k!r} does not apply to a coverage study (known: "
                                             f"{', '.join(COVERAGE_OPTIONS)})")
        integer(ctx, f"{where}.options.{k}", v, lo=COVERAGE_OPTIONS[k])
    for sc in scens:
        if sc.kind != "synthetic":
            ctx.fail(f"{where}.scenarios", f"scenario {sc.name!r} is not synthetic: a coverage study needs the "
                                           "known truth of synthetic data (KinHEC comes from reproduce --kinhec)")


def _check_options(ctx: Ctx, where: str, method: str, opts: dict, form: dict, time_limit: float) -> None:
    """The study's ``options`` and ``formulation`` tables must apply to ``method``: parsed the way the
    task will parse them (:func:`handeye_bench.methods.from_study`), so a refusal here is the one a run would hit."""
    if method in DEBUG_METHODS:
        for k, v in opts.items():
            if k != "seconds":
                ctx.fail(f"{where}.options.{k}", f"option {k!r} does not apply to method {method!r}")
            number(ctx, f"{where}.options.seconds", v, lo=0.0)
        return
    try:
        from_study(method, opts, form, time_limit=time_limit)
    except HandEyeError as exc:
        ctx.fail(where, str(exc))


def solver_names(ctx: Ctx, where: str, patterns: list[str]) -> list[str]:
    """Backend names for ``patterns``, in first-listed order without repeats: a plain name must be
    registered (HandEyeError naming the known ones otherwise); a glob (``cvxpy-*``: every CVXPY route the
    registry lists) expands over the registry. Availability is the caller's business (skip or refuse)."""
    out: list[str] = []
    for pattern in patterns:
        if any(ch in pattern for ch in "*?["):
            hits = fnmatch.filter(list(_solver_registry()), pattern)
            if not hits:
                ctx.fail(where, f"pattern {pattern!r} matches no solver (known: {', '.join(_solver_registry())})")
        elif not solver_pkg.is_registered(pattern):
            ctx.fail(where, f"unknown solver {pattern!r} (known: {', '.join(_solver_registry())})")
        else:
            hits = [pattern]
        out += [h for h in hits if h not in out]
    return out


def _solver_registry() -> dict:
    """Every backend name: ``solvers.BACKENDS`` plus ``cvxpy-<name>`` for each solver CVXPY has installed."""
    return solver_pkg.registry()


