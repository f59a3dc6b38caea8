"""Every handeye-bench method as a solver of KinHEC's benchmark (extra ``[kinhec]``).

KinHEC (the peer hand-eye / robot-world benchmark, MIT) runs the solvers of its registry
``kinhec.benchmark.SOLVERS`` through its own harness (keyframes, pairing, clock synchronisation, errors
against the ground truth, leaderboard per track and factor level). :func:`register` adds one entry per
method of this package, named ``hb-<method>`` (``hb-linf-dq``, ``hb-park``, …), beside KinHEC's 11
baselines; each is KinHEC's ``f(A, B) -> X`` solver form wrapped the way KinHEC wraps its own AX = XB
solvers (the keyframe motions in, ``{"X": X}`` out).

Frames: KinHEC's ``A_k X_k = X_k B_k`` has A_k = flange motions, B_k = camera motions of the target; this
package's ``A X = X B`` has A = camera motions, B = hand motions. So a KinHEC call ``f(A_k, B_k)`` runs
our method on A = B_k, B = A_k and returns X_k = X⁻¹ (:func:`kinhec_solver`). A method that refuses the
data (degenerate motions) or fails raises, which KinHEC records as a failed row (its rule).

Command line — KinHEC's own ``kinhec`` command with our methods registered::

    python -m handeye_bench.bench.kinhec_solvers generate --tier smoke --out DIR   # = kinhec generate
    python -m handeye_bench.bench.kinhec_solvers benchmark DIR --out OUT            # = kinhec benchmark

``benchmark`` writes KinHEC's ``results.parquet``, ``leaderboard.md`` and ``summary.json`` into OUT;
``handeye-bench report STORE --kinhec OUT`` shows them (:func:`leaderboard_section`).
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import multiprocessing
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import numpy as np
import pandas as pd
from handeye_bench.bench.progress import Phase
from handeye_bench.formulations.errors import HandEyeError
from handeye_bench.formulations.motions import Motions

from handeye_bench.methods import METHODS, estimate

PREFIX = "hb-"
#: Methods never registered: the runner's test hooks are not in METHODS; the opencv-* methods take
#: absolute poses, which KinHEC's AX = XB interface does not pass (they would get a chain built from
#: the motions, whose noise accumulates: not like-for-like).
EXCLUDED_PREFIXES = ("opencv-",)
#: KinHEC's own baselines that implement the same method as one of ours (for the comparison test and
#: the report's note).
SAME_METHOD = {"park": "park_martin", "daniilidis": "daniilidis", "tsai": "tsai_lenz",
               "horaud": "horaud_dornaika", "andreff": "andreff"}


def methods() -> list[str]:
    """The methods registered: every available method of :data:`bench.methods.METHODS` but the
    excluded ones."""
    return [m for m in METHODS if not m.startswith(EXCLUDED_PREFIXES) and METHODS[m].available()]


def kinhec_solver(method: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """KinHEC's ``f(A, B) -> X`` for one of our methods (module docstring: frames)."""

    def f(A: np.ndarray, B: np.ndarray) -> np.ndarray:
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        m = Motions(B[:, :3, :3].copy(), B[:, :3, 3].copy(), A[:, :3, :3].copy(), A[:, :3, 3].copy())
        est = estimate(m, method)
        if not est.ok:
            raise HandEyeError(f"{method}: {est.status}: {est.message or 'no answer'}")
        X = np.eye(4)
        X[:3, :3], X[:3, 3] = est.R, est.t
        return np.linalg.inv(X)

    f.__name__ = f"{PREFIX}{method}"
    return f


def _axxb(fn: Callable[[np.ndarray, np.ndarray], np.ndarray]):
    """KinHEC's wrapping of an AX = XB solver: (keyframe data, rng) → {"X": fn(A, B)}."""

    def run(data, rng):
        _, _, A, B = data
        return {"X": fn(A, B)}

    return run


def register(names: Iterable[str] | None = None) -> list[str]:
    """Add ``hb-<method>`` to ``kinhec.benchmark.SOLVERS`` (and its docs) for every method of ``names``
    (default: :func:`methods`); returns the registered solver names. Idempotent."""
    try:
        from kinhec import benchmark
    except ImportError:
        raise HandEyeError("KinHEC is not installed: pip install 'handeye-bench[kinhec]'") from None
    out = []
    for m in names if names is not None else methods():
        if m not in METHODS:
            raise HandEyeError(f"unknown method {m!r} (known: {', '.join(METHODS)})")
        key = f"{PREFIX}{m}"
        benchmark.SOLVERS[key] = _axxb(kinhec_solver(m))
        benchmark.SOLVER_DOCS[key] = f"handeye-bench {m}: {METHODS[m].description or m} (AX=XB)"
        out.append(key)
    return out


def check_folder(data: str | Path) -> Path:
    """``data`` if it is a KinHEC folder (its index ``sequences.parquet``), else HandEyeError in one line."""
    data = Path(data)
    if not (data / "sequences.parquet").is_file():
        raise HandEyeError(f"--kinhec {data}: not a KinHEC folder (no sequences.parquet; write one with "
                           "`kinhec generate --tier smoke --out DIR`)")
    return data


def kinhec_benchmark(data: str | Path, out: str | Path, tracks: list[str] | None = None,
                     workers: int = 1) -> pd.DataFrame:
    """KinHEC's ``run_benchmark`` on the folder ``data`` with KinHEC's baselines and every method of
    :func:`methods` registered, oracle synchronisation, into ``out`` (its results, leaderboard, summary).
    ``workers`` > 1 only where worker processes are forked (they inherit the registrations; a spawned
    worker would not know the ``hb-*`` solvers); KinHEC seeds per chunk, so the rows do not depend on it."""
    data, out = check_folder(data), Path(out)
    ours = register()
    from kinhec.benchmark import SOLVERS, run_benchmark

    theirs = [s for s in SOLVERS if not s.startswith(PREFIX)]
    workers = workers if multiprocessing.get_start_method() == "fork" else 1
    df = run_benchmark(data, out, [*theirs, *ours], tracks=tracks, sync_modes=["oracle"], progress=False,
                       workers=workers)
    tier = _tier(data)
    if tier:
        (out / "TIER").write_text(tier + "\n", encoding="utf-8")
    return df


# --- reproduce's KinHEC step -------------------------------------------------------------------------------

#: The KinHEC tier ``reproduce`` generates and benchmarks (KinHEC's CI-sized tier: every track).
TIER = "smoke"
#: With ``reproduce --quick``: the first sequence of every track only (KinHEC's ``--limit``).
QUICK_LIMIT = 1
#: The folder of ``reproduce``'s output that holds KinHEC's benchmark output (and what the report reads).
RESULTS = "kinhec-results"
#: What was run, beside KinHEC's outputs: a re-run with the same record is not run again (resume).
RUN_RECORD = "RUN.json"


@contextlib.contextmanager
def kinhec_tier(data: str | Path | None, quick: bool = False, workers: int = 1,
                progress: bool | None = None) -> Iterator[Path | None]:
    """The KinHEC folder ``reproduce`` works on, for as long as the ``with`` block lasts: ``data`` (a
    ``kinhec generate`` folder, ``reproduce --kinhec DATA``) when given; else KinHEC's :data:`TIER` tier made
    by KinHEC's own generator (seeded: the same sequences every time; with ``quick``: :data:`QUICK_LIMIT`
    sequence per track) in a temporary folder, removed afterwards; None without the kinhec package. One
    folder serves both the coverage study and the leaderboard, so the tier is generated once."""
    if data is not None:
        yield Path(data)
        return
    if importlib.util.find_spec("kinhec") is None:
        yield None
        return
    from kinhec.pipeline import generate_dataset

    with tempfile.TemporaryDirectory(prefix="kinhec-") as tmp, Phase("kinhec-data", 1, progress) as phase:
        folder = Path(tmp) / TIER
        phase.step(f"kinhec generate --tier {TIER}" + (f" (first {QUICK_LIMIT} per track)" if quick else ""))
        t0 = time.perf_counter()
        # work_dir: KinHEC's log and plan dump (by default a folder in the current directory)
        generate_dataset(TIER, folder, workers=workers, limit=QUICK_LIMIT if quick else None, write_card=False,
                         progress=False, work_dir=Path(tmp) / "work")
        (folder / "TIER").write_text(TIER + "\n", encoding="utf-8")
        (folder / "LIMIT").write_text(f"{QUICK_LIMIT if quick else ''}\n", encoding="utf-8")
        print(f"kinhec: generated the {TIER} tier in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        yield folder


def reproduce_kinhec(out: str | Path, data: Path | None = None, progress: bool | None = None,
                     workers: int = 1) -> Path | None:
    """``reproduce``'s KinHEC step: KinHEC's benchmark of its baselines and every method of :func:`methods`
    on the folder ``data`` (:func:`kinhec_tier`) into ``out/kinhec-results``; returns that folder, or None
    when there is no folder (no kinhec package: the report's Skipped section then says so,
    :func:`skipped_rows`). ``workers``: KinHEC's processes. Resumes: a folder whose :data:`RUN_RECORD`
    matches is not run again."""
    if data is None or importlib.util.find_spec("kinhec") is None:
        print("handeye-bench: note: no KinHEC leaderboard (pip install 'handeye-bench[kinhec]')", file=sys.stderr)
        return None
    from kinhec import __version__ as kv
    from kinhec.benchmark import SOLVERS

    results = Path(out) / RESULTS
    folder = Path(data)
    limit_file = folder / "LIMIT"
    limit = limit_file.read_text(encoding="utf-8").strip() if limit_file.is_file() else ""
    ours = methods()
    record = {"kinhec": kv, "tier": _tier(folder) or str(folder.name), "limit": int(limit) if limit else None,
              "baselines": [s for s in SOLVERS if not s.startswith(PREFIX)], "methods": ours, "sync": "oracle"}
    done = results / RUN_RECORD
    t0 = time.perf_counter()
    if (results / "results.parquet").is_file() and done.is_file() \
            and json.loads(done.read_text(encoding="utf-8")) == record:
        return results
    with Phase("kinhec", 1, progress) as phase:
        phase.step(f"kinhec benchmark: {len(record['baselines'])} baselines + {len(ours)} of our methods")
        df = kinhec_benchmark(folder, results, workers=workers)
    done.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    print(f"kinhec ({record['tier']}{', quick' if limit else ''}): {df['sequence_id'].nunique()} sequences, "
          f"{df['solver'].nunique()} solvers in {time.perf_counter() - t0:.1f} s -> {results}")
    return results


def skipped_rows(kinhec: Path | None, runs: pd.DataFrame) -> list[tuple[str, str, str]]:
    """The report's Skipped row for the KinHEC section of a ``reproduce`` run rendered without KinHEC
    results (``kinhec`` None): why (the package is absent, ``--no-kinhec``, or the folder is not beside
    the store) and how to add it; no row for other runs (``run``, ``reproduce --test-set``)."""
    if kinhec is not None or runs.empty or "command" not in runs:
        return []
    words = str(runs["command"].iloc[-1] or "").split()
    if len(words) < 2 or words[1] != "reproduce" or "--test-set" in words:
        return []
    what = "KinHEC leaderboard (our methods in KinHEC's benchmark)"
    if importlib.util.find_spec("kinhec") is None:
        return [(what, "the kinhec package is not installed", "pip install 'handeye-bench[kinhec]'")]
    if "--no-kinhec" in words:
        return [(what, "the run was given --no-kinhec", "run reproduce without --no-kinhec")]
    return [(what, f"no `{RESULTS}/` with KinHEC's results.parquet beside the store",
             f"put `{RESULTS}/` beside the store, or pass --kinhec DIR")]


# --- the report's section ---------------------------------------------------------------------------------

def leaderboard_section(folder: str | Path) -> list[str]:
    """The report's KinHEC section from a ``benchmark`` output folder: KinHEC's own per-track medians and
    success rates (its ``summary.json``) as two tables, solvers × tracks, then its whole leaderboard
    (``kinhec.benchmark.leaderboard_markdown`` of its ``results.parquet``: per track, then per factor level),
    our methods beside KinHEC's baselines, headings moved under the report's."""
    folder = Path(folder)
    results = folder / "results.parquet"
    md = ["## KinHEC: our methods in the peer benchmark's harness", ""]
    if not results.is_file():
        return md + [f"No KinHEC results in `{folder.name}` (run `python -m handeye_bench.bench.kinhec_solvers "
                     "benchmark DIR --out OUT`).", ""]
    from kinhec import __version__ as kv
    from kinhec.benchmark import leaderboard_markdown

    df = pd.read_parquet(results)
    ours = sorted(s for s in df["solver"].unique() if s.startswith(PREFIX))
    theirs = sorted(s for s in df["solver"].unique() if not s.startswith(PREFIX))
    tier = _tier(folder)
    record = folder / RUN_RECORD
    limit = json.loads(record.read_text(encoding="utf-8")).get("limit") if record.is_file() else None
    of = f" of its `{tier}` tier" if tier else ""
    if limit:
        of += f", the first {limit} of every track (`reproduce --quick`; not the whole tier),"
    md += [f"KinHEC {kv} ran {df['sequence_id'].nunique()} sequences{of} over the tracks "
           f"{', '.join(sorted(df['track'].unique()))} with its own protocol and evaluation code; "
           f"{len(ours)} handeye-bench methods (`hb-*`) beside its {len(theirs)} baselines, oracle "
           "synchronisation. The tables are KinHEC's own output (`summary.json`, `leaderboard.md`). "
           f"Methods of the same name on both sides, largest difference of the errors of X per sequence both "
           f"solved: {_same(df)}.", ""]
    md += _refusals(df)
    summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
    tracks = sorted(summary)
    solvers_ = [*theirs, *ours]

    def cell(track: str, solver: str, what: str) -> str:
        r = summary[track].get(solver)
        if r is None:
            return "–"
        if what == "fail":
            return f"{1.0 - r['success_rate']:.2f}"
        rot, tr = r["X_rot_err_deg_median"], r["X_trans_err_mm_median"]
        return "–" if rot is None else f"{rot:.3g}° / {tr:.3g} mm"

    head = ["| solver | " + " | ".join(f"`{t}`" for t in tracks) + " |", "|---|" + "---|" * len(tracks)]
    md += ["**Median error of X per track** (rotation / translation, over the sequences solved, so a method "
           "that refuses some is judged on fewer; KinHEC's `summary.json`)", "", *head,
           *(f"| {s} | " + " | ".join(cell(t, s, "med") for t in tracks) + " |" for s in solvers_), "",
           "**Failure rate per track** (1 − KinHEC's success rate: no finite X, or a refusal)", "", *head,
           *(f"| {s} | " + " | ".join(cell(t, s, "fail") for t in tracks) + " |" for s in solvers_)]
    board = leaderboard_markdown(df).splitlines()
    md += ["", "<details><summary>KinHEC's leaderboard (its `leaderboard.md`: per track, then per factor level, "
           "median rotation / translation error of X and success rate)</summary>", ""]
    for line in board[1:]:  # its title is this section's; its headings one level below the section's
        md.append("#" + line if line.startswith("#") else line)
    return md + ["", "</details>", ""]


def _refusals(df: pd.DataFrame) -> list[str]:
    """A sentence on the sequences our methods refused as degenerate (KinHEC's ``error`` column), with what
    KinHEC's baselines returned on them."""
    ours = df["solver"].str.startswith(PREFIX)
    refused = df[ours & ~df["ok"].astype(bool) & df["error"].fillna("").str.startswith("DegenerateMotionError")]
    if refused.empty:
        return []
    seqs = sorted(refused["sequence_id"].unique())
    there = df[~ours & df["sequence_id"].isin(seqs) & df["ok"].astype(bool)]
    rot, tr = there["X_rot_err_deg"], there["X_trans_err_mm"]
    out = (f"Our methods refuse {len(seqs)} sequence(s) as degenerate ({', '.join(f'`{s}`' for s in seqs)}: "
           "rotation axes (nearly) parallel, κ_t below the threshold, so the translation along the axis is "
           f"unobservable): their failure rate in the track(s) {', '.join(sorted(set(refused['track'])))} "
           "below.")
    if len(there):
        out += (f" KinHEC's baselines returned an X on them, {rot.min():.3g}–{rot.max():.3g}° and "
                f"{tr.min():.3g}–{tr.max():.3g} mm from the truth.")
    return [out, ""]


def _same(df: pd.DataFrame) -> str:
    """Per pair of :data:`SAME_METHOD` in ``df``: the largest |difference| of KinHEC's rotation and
    translation errors of X over the sequences both solved (or that they differ in which they solved)."""
    parts = []
    for ours, theirs in SAME_METHOD.items():
        a = df[df["solver"] == f"{PREFIX}{ours}"].set_index(["sequence_id", "eval_sync"])
        b = df[df["solver"] == theirs].set_index(["sequence_id", "eval_sync"])
        if a.empty or b.empty:
            continue
        both = a.index.intersection(b.index)
        okb = a.loc[both, "ok"].astype(bool) & b.loc[both, "ok"].astype(bool)
        differ = int((a.loc[both, "ok"].astype(bool) != b.loc[both, "ok"].astype(bool)).sum())
        keys = both[okb.to_numpy()]
        dr = float((a.loc[keys, "X_rot_err_deg"] - b.loc[keys, "X_rot_err_deg"]).abs().max()) if len(keys) else 0.0
        dt = float((a.loc[keys, "X_trans_err_mm"] - b.loc[keys, "X_trans_err_mm"]).abs().max()) if len(keys) else 0.0
        parts.append(f"`{PREFIX}{ours}` vs `{theirs}` {dr:.1e}° / {dt:.1e} mm"
                     + (f" ({differ} sequence(s) solved by one only)" if differ else ""))
    return "; ".join(parts) or "none here"


def _tier(folder: Path) -> str | None:
    tier = folder / "TIER"
    return tier.read_text(encoding="utf-8").strip() if tier.is_file() else None


def main(argv: list[str] | None = None) -> int:
    """``kinhec``'s command line with every handeye-bench method registered first."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] in (["-h"], ["--help"]) or not argv:
        print("usage: python -m handeye_bench.bench.kinhec_solvers KINHEC-COMMAND [ARGS]\n\n"
              "KinHEC's own command line (generate, benchmark, info, ...) with every handeye-bench method "
              "registered as a KinHEC solver (hb-<method>). Example:\n"
              "  python -m handeye_bench.bench.kinhec_solvers generate --tier smoke --out kh\n"
              "  python -m handeye_bench.bench.kinhec_solvers benchmark kh --out kh-results --sync oracle\n"
              "`kinhec COMMAND --help` documents each command.")
        return 0
    try:
        register()
        from kinhec.cli import main as kinhec_main

        kinhec_main(argv)
    except HandEyeError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if argv[0] == "benchmark":  # note the tier beside KinHEC's outputs (the report says which it ran)
        data = Path(argv[1]) if len(argv) > 1 else None
        out = Path(argv[argv.index("--out") + 1]) if "--out" in argv else (data / "benchmarks" if data else None)
        tier = _tier(data) if data is not None else None
        if out is not None and tier:
            (out / "TIER").write_text(tier + "\n", encoding="utf-8")
    if argv[0] == "generate" and "--out" in argv:
        tier = argv[argv.index("--tier") + 1] if "--tier" in argv else "smoke"
        (Path(argv[argv.index("--out") + 1]) / "TIER").write_text(tier + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
