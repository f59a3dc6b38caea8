"""The validated configuration: :class:`Scenario`, :class:`Study`, :class:`Config` and its hash."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any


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
    noise: str = "motion"  # where the noise is applied (bench.synthetic.NOISE_MODELS)
    unit: str = "m"  # the length unit the solvers see (bench.synthetic.UNITS)
    outliers: int = 0  # gross outlier motions per trial (bench.synthetic.with_outliers)
    outlier_deg: float = 0.0  # their extra rotation (deg)
    outlier_m: float = 0.0  # their extra translation (m)
    motion_deg: tuple[float, float] | None = None  # hand-motion angle range (deg); None: the paper's 17–143°
    motion_m: float | None = None  # hand-motion translation scale (m, per axis); None: the paper's 0.3 m
    # dataset
    path: str | None = None
    format: str = "auto"
    setup: str = "eye-in-hand"
    n_poses: int | None = None
    fit_motions: int = 8
    sha256: str | None = None
    windows: bool = False  # every window of n_poses consecutive poses (one point each), not only the first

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
    #: record the SDP certificate of every hd/zs/nlp-* task (sdp-* tasks always record theirs)
    certify: bool = False
    #: one method option swept over values: (name, values); each value is its own task (e.g. a threshold)
    sweep: tuple[str, tuple[float, ...]] | None = None
    #: what the study is for (:mod:`bench.config.kinds`): picks its report section; not part of the hash
    kind: str = "other"

    def option_variants(self) -> list[dict[str, Any]]:
        """The study's options, once per swept value (or once)."""
        if self.sweep is None:
            return [self.options]
        name, values = self.sweep
        return [{**self.options, name: v} for v in values]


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
           "studies": [{k: v for k, v in vars(s).items() if k != "kind"} for s in cfg.studies]}
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=list).encode()).hexdigest()


def _scenario_doc(s: Scenario) -> dict:
    d = dict(vars(s))
    if s.kind == "dataset":
        d["path"] = None  # the content hash identifies the data, not where it lives
    return d


