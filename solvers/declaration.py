"""What a backend *is*: one frozen :class:`Backend` declaration in the backend's own file.

Everything the rest of the package needs to know about a backend is read from its declaration — the
registry (:mod:`solvers`), the settings profiles (:mod:`solvers.profiles`), the benchmark matrix's
scheduling (``cost``), the timing and scaling studies (``native``, ``max_monolithic``), the environment
record (``distribution``) and the default backend (:func:`solvers.default_solver`) — so adding a backend is
its file plus one line in ``solvers.BACKENDS``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

if TYPE_CHECKING:
    from handeye_bench.formulations.conic import ConicProblem

    from .base import Settings, Solution

#: How expensive one solve is, for the matrix's scheduling: ``heavy`` backends (SeDuMi's Python port:
#: ~100× a native IPM per solve) are started first so that they do not finish last on one worker.
Cost = Literal["light", "heavy"]
#: Relative cost of one task per cost class (the runner's batching and ordering weight).
COST_WEIGHT: dict[str, float] = {"light": 1.0, "heavy": 10.0}


@dataclass(frozen=True)
class OptionNames:
    """A solver's native option names per settings profile; empty tuple / None = no such option.

    ``abs`` / ``rel`` receive the profile's absolute / relative tolerance (``min_rel``: the smallest
    relative tolerance the solver accepts, where 0 means "unset" or is divided by); ``time_limit`` (s) and
    ``max_iter`` receive ``Settings.time_limit`` / ``Settings.max_iter``; ``extra_high`` / ``extra_low``
    are fixed extra options of the ``high`` / ``low`` profiles (e.g. Clarabel's ratio test); ``quiet``
    options are set unless ``Settings.verbose`` (solvers that print even when asked not to).
    """

    abs: tuple[str, ...] = ()
    rel: tuple[str, ...] = ()
    time_limit: str | None = None
    max_iter: tuple[str, ...] = ()
    extra_high: tuple[tuple[str, object], ...] = ()
    extra_low: tuple[tuple[str, object], ...] = ()
    quiet: tuple[tuple[str, object], ...] = ()
    min_rel: float = 0.0


def _always(options: Mapping[str, object]) -> bool:
    return True


#: Largest problem (non-zeros of A) whose solver is kept: reuse pays where setup is a real share of a
#: small solve, and a kept solver of a large problem would hold tens of MB per entry for little gain.
MAX_NNZ = 200_000


@dataclass(frozen=True)
class ReusePolicy:
    """Whether and when a backend may keep its solver and update it to the next problem of the same
    structure (``Settings.reuse``): only on the problem ``classes`` listed, only when ``condition`` holds
    for the backend's native options, only up to :data:`MAX_NNZ` non-zeros, and only where the updated
    solve gives the bits of a fresh one (``why`` says what was measured)."""

    classes: frozenset[str] = frozenset()
    condition: Callable[[Mapping[str, object]], bool] = _always
    why: str = "no value update on a fixed structure"

    def permits(self, problem: ConicProblem, settings: Settings, options: Mapping[str, object]) -> bool:
        return (settings.reuse and settings.cache_key is not None and problem.problem_class in self.classes
                and problem.nnz <= MAX_NNZ and self.condition(options))

    def key(self, problem: ConicProblem, settings: Settings, options: Mapping[str, object],
            P=None) -> tuple | None:
        """The key of a kept solver for ``problem`` under ``settings`` where this policy ``permits`` reuse
        (else None): A's structure token (derived from A, never stale), the cone sizes, the sparsity of P
        as the backend passes it, and everything in the settings that decides the solver's options."""
        if not self.permits(problem, settings, options):
            return None
        pattern = None if P is None else (P.indices.tobytes(), P.indptr.tobytes())
        return problem.structure, problem.cones, pattern, settings.cache_key


#: The policy of a backend that never reuses a solver.
NEVER = ReusePolicy()


def _in_range(owner: str, field: str, value: object, lo: float = 0.0, hi: float = 1e-3) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not lo < value <= hi:
        raise ValueError(f"{owner}.{field} must be a number in ({lo:g}, {hi:g}], got {value!r}")


#: Relative translation error ‖t − t_ref‖/‖t_ref‖ allowed at the ``high`` profile (measured, not 1e-5): the
#: L∞ optimum is not sharp in t (the objective grows quadratically away from it), so a duality gap g leaves
#: t uncertain by ~√g. At ``high`` (gaps 1e-11 … 1e-10) SeDuMi lands up to 3.0e-5 from the tight reference
#: on the battery's instances (dq, seed 0), ECOS up to 2.3e-5, Clarabel up to 1.4e-5 (kron, seed 1), SCS up
#: to 1.4e-6; rotation agrees to ≤ 2.4e-6 everywhere. With each solver's ``tight_options`` all agree to
#: ≤ 1.3e-6.
HIGH_T_REL = 5e-5


@dataclass(frozen=True)
class Accuracy:
    """What the shared backend battery (``tests/solvers/test_backends.py``, run over every registered
    backend that is installed) holds this backend to, where it differs from the rest: measured facts, each
    with its measurement in a comment where it is declared. The battery itself names no backend.

    The battery's instances: 10 synthetic motions (σ_r = 0.01 rad, σ_t = 0.001 m, seeds 0–2), the L∞ SOCP,
    the L2 QP (closed-form KKT answer) and an element-wise L∞ LP of each formulation. Translation errors
    are relative, ‖t − t_ref‖ / ‖t_ref‖ (dimensionless); rotation errors are ‖R − R_ref‖_F (dimensionless).

    - ``tight_options``: native options (the solver's own names, applied over the ``high`` profile) for
      the tightest accuracy the solver reaches; empty = ``high`` is its tightest. The reference point is
      the default SOCP backend solved with its own ``tight_options``. Given as ``(name, value)`` pairs or a
      mapping (stored as pairs, so the declaration stays hashable); :attr:`tight` is the dict.
    - ``tight_t_rel``: translation error allowed against the reference with ``tight_options`` (1e-5
      unless the solver cannot get there; ‖ΔR‖_F ≤ 1e-5 always).
    - ``high_t_rel``: translation error allowed at the ``high`` profile (:data:`HIGH_T_REL`).
    - ``qp_tol``: agreement of the L2 answer at ``high`` with the closed-form KKT point z*:
      max|Δz| ≤ qp_tol · max(1, max|z*|) (data units of z), ‖ΔR‖_F ≤ qp_tol, translation error ≤ qp_tol.
    - ``qp_check_shortfall``: why the L2 answer at ``high`` may fail the independent residual check
      although it agrees with z* (agreement is still asserted); "" = it must be optimal and verified.
    - ``qp_noise_free_shortfall``: why the solver may give up at ``high`` on the noise-free
      (rank-deficient) QPs; it must then return an ``error`` record with a message, and recover X to 1e-6
      at ``default``. "" = it must recover X at ``high``.
    - ``lp_shortfall``: why the solver cannot bring the element-wise LP to ``high``; it must then stop
      with ``max_iter`` or ``inaccurate`` and fail the check (so a stale declaration fails the battery).
      "" = its LP objective must match the default LP backend's to 1e-7.
    - ``qp_inequality_shortfall``: why the solver takes no inequality rows in a QP (e.g. one KKT solve of
      an equality-constrained QP); on the half-space normalisation (one nonnegative row) it must then
      return an ``error`` record with a message, never an answer. "" = it must answer there, with a dual
      y ≥ 0 on that row.

    Every number must lie in (0, 1e-3]; a bad value raises ``ValueError`` naming the field.
    """

    tight_options: tuple[tuple[str, object], ...] | Mapping[str, object] = ()
    tight_t_rel: float = 1e-5
    high_t_rel: float = HIGH_T_REL
    qp_tol: float = 1e-6
    qp_check_shortfall: str = ""
    qp_noise_free_shortfall: str = ""
    lp_shortfall: str = ""
    qp_inequality_shortfall: str = ""

    def __post_init__(self) -> None:
        pairs = tuple(self.tight_options.items() if isinstance(self.tight_options, Mapping)
                       else self.tight_options)
        if not all(isinstance(p, tuple) and len(p) == 2 and isinstance(p[0], str) and p[0] for p in pairs):
            raise ValueError(f"Accuracy.tight_options must be (name, value) pairs or a mapping, got "
                             f"{self.tight_options!r}")
        object.__setattr__(self, "tight_options", pairs)
        for name in ("tight_t_rel", "high_t_rel", "qp_tol"):
            _in_range("Accuracy", name, getattr(self, name))
        for name in ("qp_check_shortfall", "qp_noise_free_shortfall", "lp_shortfall", "qp_inequality_shortfall"):
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"Accuracy.{name} must be a string (why), got {getattr(self, name)!r}")

    @property
    def tight(self) -> dict[str, object]:
        """``tight_options`` as a dict (a fresh one: callers may change it)."""
        return dict(self.tight_options)  # type: ignore[arg-type]


#: What a backend that declares no :class:`Accuracy` is held to.
EXPECTED = Accuracy()


@dataclass(frozen=True)
class Backend:
    """One backend: its registry ``name``, the problem classes it takes, its native option names per
    profile, what it reports, its reuse policy and cost class, and the two functions that do the work.

    ``solve(problem, settings)`` never raises for solver trouble (a failure record instead; the registry
    guards it too) and never learns which formulation it solves. ``version()`` is None when the solver is
    not importable. ``setup_reported``: ``Solution.setup_s`` is the solver's own figure (else the measured
    constructor wall). ``certifies_infeasibility``: the solver returns an infeasibility certificate (a
    default backend must). ``native``: calls the solver directly (not through a modelling layer).
    ``max_monolithic``: the largest N of a monolithic L∞ solve in the default scaling study.
    ``distribution``: the package whose version the environment record lists. ``nondeterministic``: why
    its answers are not bit-for-bit the same from one process to the next ("" when they are); a solver
    glob of a study (``cvxpy-*``) leaves such a backend out, with a note, while naming it runs it.

    ``accuracy``: what the shared backend battery holds it to (:class:`Accuracy`: its tightest options,
    tolerances and measured shortfalls; the defaults where it declares none).

    The unknown-option rule: an option of ``Settings.options`` that the solver does not know must make
    ``solve`` raise (or return an ``error`` record naming it), never be dropped silently; the registry turns
    the exception into an error record whose message names the option — or, where the solver's error
    names something else (CVXPY's SCIPY interface names its ``scipy_options`` table), the word given in
    ``unknown_option_error``. A backend whose solver drops unknown options by design says why in
    ``ignores_unknown_options`` ("" = it follows the rule); its answer must then be the normal one. The
    shared backend battery (``tests/solvers/test_backends.py``) checks every installed backend against
    its declaration.
    """

    name: str
    problem_classes: frozenset[str]
    version: Callable[[], str | None]
    solve: Callable[[ConicProblem, Settings], Solution]
    options: OptionNames = OptionNames()
    setup_reported: bool = False
    reuse: ReusePolicy = NEVER
    cost: Cost = "light"
    certifies_infeasibility: bool = True
    native: bool = True
    max_monolithic: int = 10_000
    distribution: str | None = None
    description: str = ""
    nondeterministic: str = ""
    ignores_unknown_options: str = ""
    unknown_option_error: str = ""
    accuracy: Accuracy = EXPECTED

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Backend.name must be a non-empty string, got {self.name!r}")
        if not isinstance(self.accuracy, Accuracy):
            raise ValueError(f"backend {self.name!r}: accuracy must be an Accuracy, got {type(self.accuracy).__name__}")
        if self.cost not in COST_WEIGHT:
            raise ValueError(f"backend {self.name!r}: cost must be one of {sorted(COST_WEIGHT)}, got {self.cost!r}")

    @property
    def weight(self) -> float:
        """The relative cost of one of its tasks (:data:`COST_WEIGHT`)."""
        return COST_WEIGHT[self.cost]
