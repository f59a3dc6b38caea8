"""Benchmark matrix configuration: a TOML file, validated in full before any task runs.

A config declares *scenarios* (where the motions come from) and *studies* (which methods, backends and
settings profiles run on which scenarios). :func:`load_config` reads and validates it; every problem
raises one :class:`~formulations.errors.HandEyeError` naming the file and the key, e.g.
``bench/configs/x.toml: study[0] 'fig2'.methods: unknown method 'foo' (known: ...)``.

Layout (every key is listed; anything else is an error)::

    [run]
    name = "paper"          # label of the run (default: the file's stem)
    seed = 2011             # master seed; data and method seeds derive from it and the task's inputs
    time_limit = 10.0       # seconds per estimate: passed to the solver, and the worker is killed after
                            # time_limit * repeats + kill_grace (warm-up: time_limit + kill_grace more)
    kill_grace = 2.0        # seconds
    repeats = 1             # timed estimates per task (median times are stored; accuracy from the first)
    warmup = true           # one untimed estimate per worker and (method, solver, profile, shape) first

    [[scenario]]            # synthetic data, paper protocol (bench.synthetic; spec §8)
    name = "fig2"
    kind = "synthetic"
    sigma = [0.0, 0.05, 0.1]          # rotation noise σ (rad); or {start = 0, stop = 0.1, num = 11}
    sigma_t_factor = 0.1              # σ_t = sigma_t_factor · σ (metres); or a fixed `sigma_t = 0.001`
    n_motions = 10
    trials = 100

    [[scenario]]            # a recorded pose file (bench.datasets), paper's real-data protocol
    name = "moveit"
    kind = "dataset"
    path = "@datasets/moveit/pose_samples.json"   # "@datasets/" = the recordings shipped in the package,
                                                  # or --data DIR / $HANDEYE_DATASETS first when they hold
                                                  # the file; other relative paths are relative to the
                                                  # config file
    format = "auto"                   # auto | opencv-yaml | moveit-json | csv
    setup = "eye-to-hand"             # eye-in-hand | eye-to-hand
    n_poses = 15                      # use the first n poses (default: all)
    fit_motions = 8                   # fit on consecutive motions 1..8, predict Â_i = X B_i X⁻¹ for the rest
    trials = 1                        # > 1 only makes sense with random starts (options.start = "random")
    optional = false                  # true: skip the scenario (with a warning) when the file is absent

    [[study]]
    name = "fig2"
    scenarios = ["fig2"]              # default: every scenario
    methods = ["linf-kron", "linf-dq", "hd"]
    solvers = ["clarabel"]            # conic methods (SOCP/QP) run once per compatible solver listed;
                                      # default: each method's own default. Other methods take no solver.
    profiles = ["default"]            # conic methods run once per profile; other methods use "default"
    repeats = 1                       # default: [run].repeats
    time_limit = 10.0                 # default: [run].time_limit
    options = { start = "daniilidis" }  # method options (see OPTION_KEYS)
    formulation = { refit_t = false } # formulation build options (conic and nlp methods)
    min_kappa = 0.05                  # degeneracy refusal threshold (spec §9)
    skip_unavailable = false          # true: skip methods/solvers whose optional dependency is missing

Test hooks (not for users; not in any method list): with ``[debug] enabled = true`` a study may list the
diagnostic methods of :data:`DEBUG_METHODS` (``debug-hang`` sleeps forever, ``debug-crash`` kills its own
worker process with SIGSEGV, ``debug-raise`` raises, ``debug-sleep`` sleeps ``options.seconds`` and then
returns the truth). They exist to test the runner's time limit and crash handling with real processes.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from handeye_bench.formulations.errors import HandEyeError

REPO = Path(__file__).resolve().parents[1]
CONFIG_DIR = Path(__file__).resolve().parent / "configs"
DATASETS_PREFIX = "@datasets/"

RUN_KEYS = {"name", "seed", "time_limit", "kill_grace", "repeats", "warmup"}
SYNTHETIC_KEYS = {"name", "kind", "sigma", "sigma_t_factor", "sigma_t", "n_motions", "trials"}
DATASET_KEYS = {"name", "kind", "path", "format", "setup", "n_poses", "fit_motions", "trials", "optional"}
STUDY_KEYS = {"name", "scenarios", "methods", "solvers", "profiles", "repeats", "time_limit", "options",
              "formulation", "min_kappa", "skip_unavailable"}
DEBUG_KEYS = {"enabled"}
TOP_KEYS = {"run", "scenario", "study", "debug"}
#: Method options a study may set (``MethodOptions.extra``), with their allowed values where enumerable.
OPTION_KEYS: dict[str, tuple | None] = {
    "start": ("daniilidis", "identity", "random"),
    "select": ("batch", "support"),
    "threshold": None,
    "strategy": ("monolithic", "active-set"),
    "max_iter": None,
    "seconds": None,  # debug-sleep only
}
DEBUG_METHODS = ("debug-hang", "debug-crash", "debug-raise", "debug-sleep")
FORMATS = ("auto", "opencv-yaml", "moveit-json", "csv")
SETUPS = ("eye-in-hand", "eye-to-hand")


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str  # "synthetic" | "dataset"
    trials: int = 1
    # synthetic
    sigmas: tuple[float, ...] = ()
    sigma_t_factor: float | None = None
    sigma_t_fixed: float | None = None
    n_motions: int = 10
    # dataset
    path: str | None = None
    format: str = "auto"
    setup: str = "eye-in-hand"
    n_poses: int | None = None
    fit_motions: int = 8
    sha256: str | None = None

    def sigma_t(self, sigma: float) -> float:
        """Translation noise (m) at rotation noise σ: the fixed value, or sigma_t_factor · σ."""
        if self.sigma_t_fixed is not None:
            return self.sigma_t_fixed
        return round(float(self.sigma_t_factor) * sigma, 15)


@dataclass(frozen=True)
class Study:
    name: str
    scenarios: tuple[str, ...]
    methods: tuple[str, ...]
    solvers: tuple[str, ...] | None
    profiles: tuple[str, ...]
    repeats: int
    time_limit: float
    options: dict[str, Any] = field(default_factory=dict)
    formulation: dict[str, Any] = field(default_factory=dict)
    min_kappa: float = 0.05
    skip_unavailable: bool = False


@dataclass(frozen=True)
class Config:
    name: str
    seed: int
    time_limit: float
    kill_grace: float
    repeats: int
    warmup: bool
    scenarios: dict[str, Scenario]
    studies: tuple[Study, ...]
    debug: bool = False
    path: str = ""
    text: str = ""
    skipped: tuple[str, ...] = ()  # what was skipped (optional scenarios, unavailable methods), for the log

    @property
    def hash(self) -> str:
        """sha256 of the normalised config (not of its text: comments and layout do not count)."""
        return config_hash(self)


def config_hash(cfg: Config) -> str:
    doc = {"name": cfg.name, "seed": cfg.seed, "time_limit": cfg.time_limit, "kill_grace": cfg.kill_grace,
           "repeats": cfg.repeats, "warmup": cfg.warmup, "debug": cfg.debug,
           "scenarios": {k: _scenario_doc(s) for k, s in sorted(cfg.scenarios.items())},
           "studies": [vars(s) for s in cfg.studies]}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=list).encode()).hexdigest()


def _scenario_doc(s: Scenario) -> dict:
    d = dict(vars(s))
    if s.kind == "dataset":
        d["path"] = None  # the content hash identifies the data, not where it lives
    return d


class _Ctx:
    """Error messages that name the file and the key."""

    def __init__(self, path: str):
        self.path = path

    def fail(self, where: str, msg: str):
        raise HandEyeError(f"{self.path}: {where}: {msg}" if where else f"{self.path}: {msg}")


def _skip_or_fail(ctx: _Ctx, where: str, skip: bool, skipped: list[str], note: str, error: str) -> None:
    """An unavailable method or solver: noted in ``skipped`` with ``skip_unavailable``, else an error."""
    if not skip:
        ctx.fail(where, f"{error}; set skip_unavailable = true to skip it")
    skipped.append(note)


def resolve_config_path(name: str | os.PathLike) -> Path:
    """A config path, or the name of a built-in config (``paper``, ``quick``)."""
    p = Path(name)
    if p.exists():
        return p
    builtin = CONFIG_DIR / (str(name) if str(name).endswith(".toml") else f"{name}.toml")
    if not p.suffix and builtin.exists():
        return builtin
    if builtin.exists() and p.name == builtin.name and not p.parent.exists():
        return builtin
    raise HandEyeError(f"{p}: config file not found (built-in configs: "
                       f"{', '.join(sorted(q.stem for q in CONFIG_DIR.glob('*.toml')))})")


def source_root(cwd: Path | None = None) -> Path:
    """The checkout this code runs from: the package's own parent in a source or editable install, else
    (a plain ``pip install .``, where the package lives in site-packages) the working directory when it is
    a handeye-bench checkout, else the package's parent all the same."""
    if (REPO / "pyproject.toml").is_file():
        return REPO
    here = Path.cwd() if cwd is None else cwd
    if (here / "pyproject.toml").is_file() and (here / "bench" / "config.py").is_file():
        return here
    return REPO


def resolve_data_path(raw: str, config_path: Path) -> Path:
    """``@datasets/<rel>``: the shipped recordings, or ``--data DIR`` / ``$HANDEYE_DATASETS`` first
    (:func:`bench.datasets.resolve_dataset`); other relative paths are relative to the config file."""
    if raw.startswith(DATASETS_PREFIX):
        from handeye_bench.bench.datasets import resolve_dataset

        return resolve_dataset(raw[len(DATASETS_PREFIX):])
    p = Path(raw).expanduser()
    return p if p.is_absolute() else (config_path.resolve().parent / p)


def load_config(path: str | os.PathLike, text: str | None = None) -> Config:
    """Read and validate a config file (or ``text`` with ``path`` as its name). Raises HandEyeError."""
    cpath = Path(path) if text is not None else resolve_config_path(path)
    if text is None:
        if cpath.is_dir():
            raise HandEyeError(f"{cpath}: is a directory, not a config file")
        text = cpath.read_text(encoding="utf-8")
    ctx = _Ctx(str(cpath))
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        ctx.fail("", f"not valid TOML: {exc}")
    return parse_config(doc, ctx, cpath, text)


def parse_config(doc: dict, ctx: _Ctx, cpath: Path, text: str = "") -> Config:
    _keys(ctx, "", doc, TOP_KEYS, "top-level table")
    run = _table(ctx, "run", doc.get("run", {}))
    _keys(ctx, "run", run, RUN_KEYS)
    debug_t = _table(ctx, "debug", doc.get("debug", {}))
    _keys(ctx, "debug", debug_t, DEBUG_KEYS)
    debug = _bool(ctx, "debug.enabled", debug_t.get("enabled", False))

    name = _str(ctx, "run.name", run.get("name", cpath.stem))
    seed = _int(ctx, "run.seed", run.get("seed", 0), lo=0)
    time_limit = _num(ctx, "run.time_limit", run.get("time_limit", 30.0), positive=True)
    kill_grace = _num(ctx, "run.kill_grace", run.get("kill_grace", 2.0), lo=0.0)
    repeats = _int(ctx, "run.repeats", run.get("repeats", 1), lo=1)
    warmup = _bool(ctx, "run.warmup", run.get("warmup", True))

    skipped: list[str] = []
    scenarios: dict[str, Scenario] = {}
    for where, sname, s in _named_tables(ctx, doc, "scenario"):
        kind = s.get("kind", "synthetic")
        if kind == "synthetic":
            sc = _synthetic(ctx, where, sname, s)
        elif kind == "dataset":
            sc = _dataset(ctx, where, sname, s, cpath)
            if sc is None:
                skipped.append(f"scenario {sname!r}: dataset file absent (optional)")
                scenarios[sname] = None  # type: ignore[assignment]
                continue
        else:
            ctx.fail(f"{where}.kind", f"unknown scenario kind {kind!r}: use 'synthetic' or 'dataset'")
        scenarios[sname] = sc

    studies = []
    for where, sname, st in _named_tables(ctx, doc, "study"):
        studies.append(_study(ctx, where, sname, st, scenarios, repeats, time_limit, debug, skipped))
    scenarios = {k: v for k, v in scenarios.items() if v is not None}
    return Config(name, seed, time_limit, kill_grace, repeats, warmup, scenarios, tuple(studies), debug,
                  str(cpath), text, tuple(skipped))


def _synthetic(ctx: _Ctx, where: str, name: str, s: dict) -> Scenario:
    _keys(ctx, where, s, SYNTHETIC_KEYS)
    if "sigma" not in s:
        ctx.fail(f"{where}.sigma", "missing: give a list of noise levels (rad) or {start, stop, num}")
    raw = s["sigma"]
    if isinstance(raw, dict):
        _keys(ctx, f"{where}.sigma", raw, {"start", "stop", "num"})
        for k in ("start", "stop", "num"):
            if k not in raw:
                ctx.fail(f"{where}.sigma.{k}", "missing")
        lo = _num(ctx, f"{where}.sigma.start", raw["start"])
        hi = _num(ctx, f"{where}.sigma.stop", raw["stop"])
        num = _int(ctx, f"{where}.sigma.num", raw["num"], lo=1)
        sig = [lo + (hi - lo) * k / (num - 1) for k in range(num)] if num > 1 else [lo]
    elif isinstance(raw, list):
        if not raw:
            ctx.fail(f"{where}.sigma", "empty list")
        sig = [_num(ctx, f"{where}.sigma[{k}]", v) for k, v in enumerate(raw)]
    else:
        sig = [_num(ctx, f"{where}.sigma", raw)]
    sig = [round(float(v), 12) for v in sig]
    for k, v in enumerate(sig):
        if v < 0:
            ctx.fail(f"{where}.sigma[{k}]", f"noise level {v} < 0")
    if len(set(sig)) != len(sig):
        ctx.fail(f"{where}.sigma", "duplicate noise levels")
    if "sigma_t" in s and "sigma_t_factor" in s:
        ctx.fail(f"{where}.sigma_t",
                 "give either sigma_t (fixed, m) or sigma_t_factor (σ_t = factor·σ), not both")
    fixed = factor = None
    if "sigma_t" in s:
        fixed = _num(ctx, f"{where}.sigma_t", s["sigma_t"])
        if fixed < 0:
            ctx.fail(f"{where}.sigma_t", f"noise level {fixed} < 0")
    else:
        factor = _num(ctx, f"{where}.sigma_t_factor", s.get("sigma_t_factor", 0.1))
        if factor < 0:
            ctx.fail(f"{where}.sigma_t_factor", f"{factor} < 0")
    n = _int(ctx, f"{where}.n_motions", s.get("n_motions", 10), lo=2)
    trials = _int(ctx, f"{where}.trials", s.get("trials", 1), lo=1)
    return Scenario(name, "synthetic", trials, tuple(sig), factor, fixed, n)


def _dataset(ctx: _Ctx, where: str, name: str, s: dict, cpath: Path) -> Scenario | None:
    _keys(ctx, where, s, DATASET_KEYS)
    if "path" not in s:
        ctx.fail(f"{where}.path", "missing: the pose file of a dataset scenario")
    raw = _str(ctx, f"{where}.path", s["path"])
    p = resolve_data_path(raw, cpath)
    optional = _bool(ctx, f"{where}.optional", s.get("optional", False))
    fmt = _choice(ctx, f"{where}.format", s.get("format", "auto"), FORMATS)
    setup = _choice(ctx, f"{where}.setup", s.get("setup", "eye-in-hand"), SETUPS)
    n_poses = s.get("n_poses")
    if n_poses is not None:
        n_poses = _int(ctx, f"{where}.n_poses", n_poses, lo=3)
    fit = _int(ctx, f"{where}.fit_motions", s.get("fit_motions", 8), lo=2)
    trials = _int(ctx, f"{where}.trials", s.get("trials", 1), lo=1)
    if not p.is_file():
        if optional:
            return None
        ctx.fail(f"{where}.path", f"dataset file not found: {p}")
    data = p.read_bytes()
    return Scenario(name, "dataset", trials, path=str(p.resolve()), format=fmt, setup=setup, n_poses=n_poses,
                    fit_motions=fit, sha256=hashlib.sha256(data).hexdigest())


def _study(ctx: _Ctx, where: str, name: str, st: dict, scenarios: dict, repeats: int, time_limit: float,
           debug: bool, skipped: list[str]) -> Study:
    from handeye_bench.bench.methods import METHODS
    from handeye_bench.solvers.base import PROFILES

    from handeye_bench import solvers as solver_pkg

    _keys(ctx, where, st, STUDY_KEYS)
    scen = _str_list(ctx, f"{where}.scenarios", st.get("scenarios", [k for k in scenarios]))
    for s in scen:
        if s not in scenarios:
            ctx.fail(f"{where}.scenarios", f"unknown scenario {s!r} (defined: {', '.join(scenarios)})")
    scen = [s for s in scen if scenarios[s] is not None]
    if "methods" not in st:
        ctx.fail(f"{where}.methods", "missing: list the methods to run")
    methods = _str_list(ctx, f"{where}.methods", st["methods"])
    if not methods:
        ctx.fail(f"{where}.methods", "empty list")
    skip = _bool(ctx, f"{where}.skip_unavailable", st.get("skip_unavailable", False))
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
        solv = _str_list(ctx, f"{where}.solvers", st["solvers"])
        if not solv:
            ctx.fail(f"{where}.solvers", "empty list")
        kept = []
        for s in solv:
            if s not in solver_pkg.BACKENDS and not (s.startswith("cvxpy-") and s in _solver_registry()):
                known = ", ".join(_solver_registry())
                ctx.fail(f"{where}.solvers", f"unknown solver {s!r} (known: {known})")
            if not solver_pkg.is_available(s):
                _skip_or_fail(ctx, f"{where}.solvers", skip, skipped, f"study {name!r}: solver {s!r} not installed",
                              f"solver {s!r} is not installed")
                continue
            kept.append(s)
        solv = tuple(kept)
    profiles = _str_list(ctx, f"{where}.profiles", st.get("profiles", ["default"]))
    for p in profiles:
        if p not in PROFILES:
            ctx.fail(f"{where}.profiles", f"unknown profile {p!r} (known: {', '.join(PROFILES)})")
    rep = _int(ctx, f"{where}.repeats", st.get("repeats", repeats), lo=1)
    tl = _num(ctx, f"{where}.time_limit", st.get("time_limit", time_limit), positive=True)
    opts = _table(ctx, f"{where}.options", st.get("options", {}))
    for k, v in opts.items():
        if k not in OPTION_KEYS:
            ctx.fail(f"{where}.options.{k}", f"unknown option (known: {', '.join(OPTION_KEYS)})")
        allowed = OPTION_KEYS[k]
        if allowed is not None and v not in allowed:
            ctx.fail(f"{where}.options.{k}", f"{v!r} is not one of {', '.join(allowed)}")
        if allowed is None:
            _num(ctx, f"{where}.options.{k}", v)
    if opts.get("select") and "threshold" not in opts:
        ctx.fail(f"{where}.options.threshold", "missing: options.select needs a threshold")
    form = _table(ctx, f"{where}.formulation", st.get("formulation", {}))
    mk = _num(ctx, f"{where}.min_kappa", st.get("min_kappa", 0.05), lo=0.0)
    return Study(name, tuple(scen), tuple(kept_methods), solv, tuple(profiles), rep, tl, dict(opts),
                 dict(form), mk, skip)


def _solver_registry() -> dict:
    """Every backend name: ``solvers.BACKENDS`` plus ``cvxpy-<name>`` for each solver CVXPY has installed."""
    from handeye_bench import solvers as solver_pkg

    reg = getattr(solver_pkg, "registry", None)
    try:
        return reg() if reg is not None else dict(solver_pkg.BACKENDS)
    except ImportError:
        return dict(solver_pkg.BACKENDS)


# --- small typed readers -------------------------------------------------------------------------------

def _named_tables(ctx: _Ctx, doc: dict, key: str):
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
        t = _table(ctx, where, t)
        name = _str(ctx, f"{where}.name", t.get("name", f"{key}{i}"))
        where = f"{key}[{i}] {name!r}"
        if name in seen:
            ctx.fail(f"{where}.name", f"duplicate {key} name {name!r}")
        seen.add(name)
        yield where, name, t


def _keys(ctx: _Ctx, where: str, d: dict, allowed: set[str], what: str = "") -> None:
    for k in d:
        if k not in allowed:
            inside = f" in {what}" if what else ""
            ctx.fail(f"{where}.{k}" if where else k,
                     f"unknown key {k!r}{inside} (allowed: {', '.join(sorted(allowed))})")


def _table(ctx: _Ctx, where: str, v: Any) -> dict:
    if not isinstance(v, dict):
        ctx.fail(where, f"must be a table, got {type(v).__name__}")
    return v


def _str(ctx: _Ctx, where: str, v: Any) -> str:
    if not isinstance(v, str) or not v:
        ctx.fail(where, f"must be a non-empty string, got {v!r}")
    return v


def _str_list(ctx: _Ctx, where: str, v: Any) -> list[str]:
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        ctx.fail(where, f"must be a list of strings, got {v!r}")
    return list(v)


def _bool(ctx: _Ctx, where: str, v: Any) -> bool:
    if not isinstance(v, bool):
        ctx.fail(where, f"must be true or false, got {v!r}")
    return v


def _int(ctx: _Ctx, where: str, v: Any, lo: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        ctx.fail(where, f"must be an integer, got {v!r}")
    if lo is not None and v < lo:
        ctx.fail(where, f"must be >= {lo}, got {v}")
    return v


def _num(ctx: _Ctx, where: str, v: Any, positive: bool = False, lo: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        ctx.fail(where, f"must be a finite number, got {v!r}")
    if positive and v <= 0:
        ctx.fail(where, f"must be > 0, got {v}")
    if lo is not None and v < lo:
        ctx.fail(where, f"must be >= {lo}, got {v}")
    return float(v)


def _choice(ctx: _Ctx, where: str, v: Any, allowed: tuple[str, ...]) -> str:
    if v not in allowed:
        ctx.fail(where, f"{v!r} is not one of {', '.join(allowed)}")
    return v
