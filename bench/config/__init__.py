"""Benchmark matrix configuration: a TOML file, validated in full before any task runs.

One module per section: :mod:`.paths` (config names, ``@datasets/``), :mod:`.readers` (typed TOML
readers), :mod:`.scenarios`, :mod:`.studies` and :mod:`.model` (the validated dataclasses); this module
reads a file and the ``[run]`` / ``[debug]`` tables.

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

    [[scenario]]            # synthetic data, paper protocol (bench.synthetic; docs/mathematics.md §8)
    name = "fig2"
    kind = "synthetic"
    sigma = [0.0, 0.05, 0.1]          # rotation noise σ (rad); or {start = 0, stop = 0.1, num = 11}
    sigma_t_factor = 0.1              # σ_t = sigma_t_factor · σ (metres); or a fixed `sigma_t = 0.001`
    n_motions = 10
    trials = 100
    # motion_deg = [2, 6]             # hand-motion angles uniform in this range (deg); default the paper's
    #                                 # [17.2, 143.2] (0.3–2.5 rad); motion_m = 2.0: translation entries
    #                                 # N(0, motion_m²) m (default 0.3): the geometry study's conditions

    [[scenario]]            # a recorded pose file (handeye_bench.pose_files), paper's real-data protocol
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
    kind = "fig2"                     # what the study is for: picks its report section (bench/config/kinds.py,
                                      # docs/configs.md); default: the kind its name implies, else "other"
    scenarios = ["fig2"]              # default: every scenario
    methods = ["linf-kron", "linf-dq", "hd"]
    solvers = ["clarabel"]            # conic methods (SOCP/QP) run once per compatible solver listed;
                                      # default: each method's own default. Other methods take no solver.
    profiles = ["default"]            # conic methods run once per profile; other methods use "default"
    repeats = 1                       # default: [run].repeats
    time_limit = 10.0                 # default: [run].time_limit
    options = { start = "daniilidis" }  # method options: strategy, select, threshold, start, and the
                                      # method's own (handeye_bench.options; refused where they do not apply)
    formulation = { refit_t = false } # formulation build options (the formulation's declared schema)
    min_kappa = 0.05                  # degeneracy refusal threshold (docs/mathematics.md §9)
    skip_unavailable = false          # true: skip methods/solvers whose optional dependency is missing
    certify = false                   # true: hd/zs/nlp-* tasks record their SDP certificate (cert_* columns)

Test hooks (not for users; not in any method list): with ``[debug] enabled = true`` a study may list the
diagnostic methods of :data:`DEBUG_METHODS` (``debug-hang`` sleeps forever, ``debug-crash`` kills its own
worker process with SIGSEGV, ``debug-raise`` raises, ``debug-sleep`` sleeps ``options.seconds`` and then
returns the truth). They exist to test the runner's time limit and crash handling with real processes.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from handeye_bench.formulations.errors import HandEyeError

from .kinds import SINGLE_KINDS
from .model import Config, Scenario, Study, config_hash
from .paths import CONFIG_DIR, DATASETS_PREFIX, REPO, resolve_config_path, resolve_data_path, source_root
from .readers import Ctx, boolean, check_keys, integer, named_tables, number, string, table
from .scenarios import FORMATS, SETUPS, dataset, synthetic
from .studies import DEBUG_METHODS, study

RUN_KEYS = {"name", "seed", "time_limit", "kill_grace", "repeats", "warmup"}
DEBUG_KEYS = {"enabled"}
TOP_KEYS = {"run", "scenario", "study", "debug"}

__all__ = ["Config", "Scenario", "Study", "config_hash", "load_config", "parse_config", "resolve_config_path",
           "resolve_data_path", "source_root", "CONFIG_DIR", "DATASETS_PREFIX", "REPO",
           "DEBUG_METHODS", "FORMATS", "SETUPS"]


def load_config(path: str | os.PathLike, text: str | None = None) -> Config:
    """Read and validate a config file (or ``text`` with ``path`` as its name). Raises HandEyeError."""
    cpath = Path(path) if text is not None else resolve_config_path(path)
    if text is None:
        if cpath.is_dir():
            raise HandEyeError(f"{cpath}: is a directory, not a config file")
        text = cpath.read_text(encoding="utf-8")
    ctx = Ctx(str(cpath))
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        ctx.fail("", f"not valid TOML: {exc}")
    return parse_config(doc, ctx, cpath, text)


def parse_config(doc: dict, ctx: Ctx, cpath: Path, text: str = "") -> Config:
    check_keys(ctx, "", doc, TOP_KEYS, "top-level table")
    run = table(ctx, "run", doc.get("run", {}))
    check_keys(ctx, "run", run, RUN_KEYS)
    debug_t = table(ctx, "debug", doc.get("debug", {}))
    check_keys(ctx, "debug", debug_t, DEBUG_KEYS)
    debug = boolean(ctx, "debug.enabled", debug_t.get("enabled", False))

    name = string(ctx, "run.name", run.get("name", cpath.stem))
    seed = integer(ctx, "run.seed", run.get("seed", 0), lo=0)
    if seed >= 2**63:  # TOML integers are signed 64-bit, and the store keeps seeds as SQLite INTEGERs
        ctx.fail("run.seed", f"must be < 2**63 (a signed 64-bit integer), got {seed}")
    time_limit = number(ctx, "run.time_limit", run.get("time_limit", 30.0), positive=True)
    kill_grace = number(ctx, "run.kill_grace", run.get("kill_grace", 2.0), lo=0.0)
    repeats = integer(ctx, "run.repeats", run.get("repeats", 1), lo=1)
    warmup = boolean(ctx, "run.warmup", run.get("warmup", True))

    skipped: list[str] = []
    scenarios: dict[str, Scenario] = {}
    for where, sname, s in named_tables(ctx, doc, "scenario"):
        kind = s.get("kind", "synthetic")
        if kind == "synthetic":
            sc = synthetic(ctx, where, sname, s)
        elif kind == "dataset":
            sc = dataset(ctx, where, sname, s, cpath)
            if sc is None:
                skipped.append(f"scenario {sname!r}: dataset file absent (optional)")
                scenarios[sname] = None  # type: ignore[assignment]
                continue
        else:
            ctx.fail(f"{where}.kind", f"unknown scenario kind {kind!r}: use 'synthetic' or 'dataset'")
        scenarios[sname] = sc

    studies = []
    for where, sname, st in named_tables(ctx, doc, "study"):
        studies.append(study(ctx, where, sname, st, scenarios, repeats, time_limit, debug, skipped))
        twin = next((o for o in studies[:-1] if o.kind == studies[-1].kind and o.kind in SINGLE_KINDS), None)
        if twin is not None:  # the report would pool the two studies' rows in one section
            ctx.fail(f"{where}.kind", f"kind {twin.kind!r} is already the kind of study {twin.name!r} "
                                      "(one study of this kind per config)")
    scenarios = {k: v for k, v in scenarios.items() if v is not None}
    return Config(name, seed, time_limit, kill_grace, repeats, warmup, scenarios, tuple(studies), debug,
                  str(cpath), text, tuple(skipped))


