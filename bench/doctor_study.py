"""Acceptance study of the data doctor: ``python -m handeye_bench.bench.doctor_study [--trials N] [--seed S]``.

Detection: synthetic sessions (:func:`bench.synthetic.synthetic_poses`, 15 poses, σ cycling over
0, 0.01, …, 0.05 rad with σ_t = 0.1 σ m, both setups alternately) with one mistake each; a mistake is *found*
when the doctor reports an error, *named* when an error carries the mistake's code (and, for mis-paired
samples, exactly the samples that were mis-paired). False alarms (an error on correct data): the paper's
Fig. 2 protocol at every σ of its grid (10 motions, :func:`bench.synthetic.synthetic_motions`, chained into
poses), 15-pose sessions with noise on every pose, both shipped recordings (the whole recording and random
15-sample subsets) and KinHEC's ``smoke`` sequences when the kinhec package is installed (generated offline
into a temporary folder, or read from ``--kinhec-dir``; its ``outliers`` track, whose sequences carry injected
outliers, is counted apart). Degenerate data (κ_t below the threshold, which calibrate refuses on its own) are
counted apart from the false alarms. Every draw comes from the seed; the table is printed as Markdown.

``--timing ROUNDS`` instead measures the doctor's cost side by side (:func:`timing`): ``calibrate(hand, eye,
solver=..., bootstrap=0)`` of linf-dq at N = 10 with and without the doctor, per backend, thread CPU beside wall,
paired per round in a random order, with the bootstrap and the doctor alone on their own lines.
"""

from __future__ import annotations

import argparse
import csv
import functools
import os
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from handeye_bench.bench.synthetic import synthetic_motions, synthetic_poses
from handeye_bench.bench.testsets import kinhec
from handeye_bench.formulations.geometry import invert_transform
from handeye_bench.formulations.motions import DEFAULT_MIN_KAPPA, motions_from_poses
from scipy.spatial.transform import Rotation

import handeye_bench
from handeye_bench.doctor import DataMistakeError, diagnose, refuse_mistakes
from handeye_bench.pose_files import SHIPPED, load_poses
from handeye_bench.uncertainty import DEFAULT_BOOTSTRAP

SIGMAS = (0.0, 0.01, 0.02, 0.03, 0.04, 0.05)
FIG2_SIGMAS = tuple(np.round(np.linspace(0.0, 0.1, 11), 3))
N_POSES = 15
SETUPS = ("eye-in-hand", "eye-to-hand")


def _session(trial: int, seed: int, n: int = N_POSES, setup: str | None = None):
    sigma = SIGMAS[trial % len(SIGMAS)]
    setup = setup or SETUPS[trial % 2]
    return synthetic_poses(n, sigma, 0.1 * sigma, seed + trial, setup), sigma


def _write_xyzw_csv(path: Path, hand: np.ndarray, eye: np.ndarray) -> None:
    """A CSV whose hand_qw..qz / eye_qw..qz columns hold x, y, z, w (a scalar-last export)."""
    cols = [f"{s}_{c}" for s in ("hand", "eye") for c in ("tx", "ty", "tz", "qw", "qx", "qy", "qz")]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for H, E in zip(hand, eye, strict=True):
            row = []
            for T in (H, E):
                row += [*map(repr, T[:3, 3].tolist()), *map(repr, Rotation.from_matrix(T[:3, :3]).as_quat().tolist())]
            w.writerow(row)


# Each mistake: trial → (hand, eye, declared setup, quaternions tried, expected code, expected samples or None).
def _units(trial, seed, tmp):
    s, _ = _session(trial, seed)
    hand, eye = s.hand.copy(), s.eye.copy()
    side = (hand, eye)[(trial // 2) % 2]
    side[:, :3, 3] *= (1000.0, 100.0)[(trial // 4) % 2]  # millimetres or centimetres on one side
    return hand, eye, s.setup, True, "units", None


def _setup(trial, seed, tmp):
    s, _ = _session(trial, seed)
    return s.hand, s.eye, SETUPS[1 - SETUPS.index(s.setup)], True, "setup-or-inverted-eye", None


def _inverted_eye(trial, seed, tmp):
    s, _ = _session(trial, seed)
    return s.hand, invert_transform(s.eye), s.setup, True, "setup-or-inverted-eye", None


def _inverted_hand(trial, seed, tmp):
    s, _ = _session(trial, seed)
    return invert_transform(s.hand), s.eye, s.setup, True, "inverted-hand", None


def _xyzw(trial, seed, tmp):
    s, _ = _session(trial, seed)
    path = Path(tmp) / f"xyzw_{trial}.csv"
    _write_xyzw_csv(path, s.hand, s.eye)
    ps = load_poses(path)
    return ps.hand, ps.eye, s.setup, True, "quaternion-order", None


def _mis_paired(trial, seed, tmp):
    s, _ = _session(trial, seed, N_POSES + 1)
    hand, eye = s.hand[:N_POSES].copy(), s.eye[:N_POSES].copy()
    m = 1 + trial % 3
    rng = np.random.default_rng([seed, trial, 0xD0C])
    idx = np.sort(rng.choice(N_POSES, size=m, replace=False))
    if m == 1:  # the image of a pose that was not recorded (e.g. a stale frame of the next stop)
        eye[idx[0]] = s.eye[N_POSES]
    else:  # the eye poses of m samples rotated among them
        eye[idx] = eye[np.roll(idx, 1)]
    return hand, eye, s.setup, True, "mis-paired", tuple(int(i) for i in idx)


def _time_offset(trial, seed, tmp):
    s, _ = _session(trial, seed, N_POSES + 1)
    if (trial // 2) % 2:
        return s.hand[:-1], s.eye[1:], s.setup, True, "time-offset", None
    return s.hand[1:], s.eye[:-1], s.setup, True, "time-offset", None


MISTAKES: dict[str, Callable] = {
    "mm or cm on one side": _units, "wrong setup": _setup, "inverted eye poses": _inverted_eye,
    "inverted hand poses": _inverted_hand, "xyzw quaternion order (CSV)": _xyzw,
    "1-3 mis-paired samples of 15": _mis_paired, "one-sample time offset": _time_offset,
}


def hook_refuses(hand: np.ndarray, eye: np.ndarray, setup: str, quaternions: bool = True) -> bool:
    """Whether calibrate's hook (the screening doctor before every calibration) refuses the data."""
    try:
        refuse_mistakes(hand, eye, setup, motions_from_poses(hand, eye, setup), DEFAULT_MIN_KAPPA, quaternions)
    except DataMistakeError:
        return True
    return False


def detection(trials: int, seed: int) -> list[tuple[str, int, int, int, int]]:
    """(mistake, datasets, found, named, refused by calibrate's hook) per mistake."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, make in MISTAKES.items():
            found = named = refused = 0
            for t in range(trials):
                hand, eye, setup, quats, code, samples = make(t, seed, tmp)
                d = diagnose(hand, eye, setup=setup, quaternions=quats, advice=False)
                found += not d.ok
                named += any(f.code == code and (samples is None or set(f.samples) == set(samples))
                             for f in d.mistakes)
                refused += hook_refuses(hand, eye, setup, quats)
            rows.append((name, trials, found, named, refused))
    return rows


def _clean_cases(trials: int, seed: int) -> Iterator[tuple[str, Iterator]]:
    for sigma in FIG2_SIGMAS:
        def fig2(sigma=sigma):
            for t in range(trials):
                m = synthetic_motions(10, sigma, 0.1 * sigma, seed + t).motions
                eye, hand = m.absolute_poses()  # eye-in-hand chain: A^abs = eye, B^abs = hand
                yield hand, eye, "eye-in-hand"
        yield f"Fig. 2 protocol, sigma {sigma:g} (10 motions)", fig2()
    for sigma in FIG2_SIGMAS:
        def poses(sigma=sigma):
            for t in range(trials):
                s = synthetic_poses(N_POSES, sigma, 0.1 * sigma, seed + t, SETUPS[t % 2])
                yield s.hand, s.eye, s.setup
        yield f"15 poses, pose noise, sigma {sigma:g}", poses()
    for folder, (file, _, setup) in SHIPPED.items():
        ps = load_poses(f"@datasets/{folder}/{file}")

        def subsets(ps=ps, setup=setup):
            yield ps.hand, ps.eye, setup
            rng = np.random.default_rng([seed, 0x5AB])
            for _ in range(trials):
                idx = np.sort(rng.choice(ps.n, size=min(N_POSES, ps.n), replace=False))
                yield ps.hand[idx], ps.eye[idx], setup
        yield f"{folder} recording ({setup}): whole + {trials} subsets of {N_POSES}", subsets()
    if kinhec.available():
        yield "KinHEC smoke sequences, every track but outliers", _kinhec_cases(lambda t: t != "outliers")
        yield "KinHEC smoke, track outliers (outliers injected: an error is a detection)", \
            _kinhec_cases(lambda t: t == "outliers")


#: A KinHEC smoke folder (``--kinhec-dir``); None: generate one in a temporary folder.
KINHEC_DIR: str | None = None


def _kinhec_cases(tracks: Callable[[str], bool]) -> Iterator:
    from kinhec.pipeline import generate_dataset  # optional dependency: only when it is installed

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(KINHEC_DIR or tmp) / "kinhec"
        if not (root / kinhec.INDEX).is_file():
            generate_dataset("smoke", root, workers=1, write_card=False, work_dir=Path(tmp) / "work")
        index = root / kinhec.INDEX
        for seq in kinhec.sequences(index):
            if not tracks(seq["track"]):
                continue
            m, _, _ = kinhec.motions(str(index), seq["sequence_id"])
            eye, hand = m.absolute_poses()  # KinHEC's keyframe motions chained into poses (eye-in-hand chain)
            yield hand, eye, "eye-in-hand"


def false_alarms(trials: int, seed: int) -> list[tuple[str, int, int, int, int, int]]:
    """(data, datasets, alarms (an error other than degenerate), refused by the hook, degenerate (calibrate's own
    κ_t refusal), with a warning) per kind of correct data."""
    rows = []
    for name, cases in _clean_cases(trials, seed):
        n = alarms = refused = degenerate = warned = 0
        for hand, eye, setup in cases:
            d = diagnose(hand, eye, setup=setup, advice=False)
            n += 1
            alarms += any(f.code != "degenerate" for f in d.mistakes)
            degenerate += "degenerate" in d.codes("error")
            refused += hook_refuses(hand, eye, setup)
            warned += bool(d.codes("warning"))
        rows.append((name, n, alarms, refused, degenerate, warned))
    return rows


#: The backends the timing compares: the default one (None: calibrate's choice) and qoco (the fastest native).
TIMING_SOLVERS = (None, "qoco")


@dataclass(frozen=True)
class Timing:
    """Side-by-side cost of the doctor in ``calibrate(hand, eye, solver=..., bootstrap=0)`` of linf-dq at N = 10
    (11 poses): medians over rounds of the per-round medians (s), thread CPU and wall, with and without the
    doctor, and the medians of the per-round ratios with / without (paired: both measured in the same round,
    in a random order)."""

    solver: str
    cpu_with: float
    cpu_without: float
    cpu_ratio: float
    wall_with: float
    wall_without: float
    wall_ratio: float

    def line(self) -> str:
        return (f"calibrate linf-dq N=10, solver {self.solver}, bootstrap=0: thread CPU {self.cpu_with * 1e3:.2f} ms "
                f"with the doctor, {self.cpu_without * 1e3:.2f} ms without (doctor "
                f"{(self.cpu_with - self.cpu_without) * 1e3:.2f} ms), median paired ratio {self.cpu_ratio:.3f} "
                f"(+{(self.cpu_ratio - 1) * 100:.1f} %); wall {self.wall_with * 1e3:.2f} / "
                f"{self.wall_without * 1e3:.2f} ms, ratio {self.wall_ratio:.3f} (+{(self.wall_ratio - 1) * 100:.1f} %)")


def _timed(f: Callable[[], object], calls: int) -> tuple[float, float]:
    """(median thread CPU, median wall) of ``calls`` calls of f (s)."""
    cpu, wall = [], []
    for _ in range(calls):
        c0, w0 = time.thread_time(), time.perf_counter()
        f()
        wall.append(time.perf_counter() - w0)
        cpu.append(time.thread_time() - c0)
    return float(np.median(cpu)), float(np.median(wall))


def timing(rounds: int, seed: int, calls: int = 5) -> tuple[list[Timing], tuple[float, float], float]:
    """The doctor's cost per backend of :data:`TIMING_SOLVERS` (:class:`Timing`), the bootstrap's own cost
    (median thread CPU and wall of ``calibrate`` with the default bootstrap minus the same call with
    ``bootstrap=0``, s, over a few rounds) and the doctor alone (``refuse_mistakes`` as calibrate calls it,
    median thread CPU, s). Each round times ``calls`` calls of each variant, in a random order per round."""
    with warnings.catch_warnings():  # (calibrate's one-line warnings, e.g. a motion near pi, are not timed apart)
        warnings.simplefilter("ignore")
        return _timing(rounds, seed, calls)


def _timing(rounds: int, seed: int, calls: int) -> tuple[list[Timing], tuple[float, float], float]:
    s = synthetic_poses(11, 0.01, 0.001, seed)
    rng = np.random.default_rng([seed, 0x71])
    out = []
    for solver in TIMING_SOLVERS:
        calls_of = {ignore: functools.partial(handeye_bench.calibrate, s.hand, s.eye, solver=solver, bootstrap=0,
                                              ignore_doctor=ignore) for ignore in (False, True)}
        for f in calls_of.values():  # warm up both paths
            for _ in range(3):
                f()
        name = solver or handeye_bench.calibrate(s.hand, s.eye, bootstrap=0).solver
        per = {False: [], True: []}
        for _ in range(rounds):
            for ignore in rng.permutation([False, True]):
                per[bool(ignore)].append(_timed(calls_of[bool(ignore)], calls))
        (cw, ww), (co, wo) = (np.array(per[False]).T, np.array(per[True]).T)
        out.append(Timing(str(name), float(np.median(cw)), float(np.median(co)), float(np.median(cw / co)),
                          float(np.median(ww)), float(np.median(wo)), float(np.median(ww / wo))))
    boot = []
    for _ in range(max(3, rounds // 20)):  # ~0.2 s a call: a few rounds
        with_b = _timed(lambda: handeye_bench.calibrate(s.hand, s.eye), 1)
        without_b = _timed(lambda: handeye_bench.calibrate(s.hand, s.eye, bootstrap=0), 1)
        boot.append((with_b[0] - without_b[0], with_b[1] - without_b[1]))
    m = motions_from_poses(s.hand, s.eye, s.setup)
    R = np.concatenate([s.hand, s.eye])[:, :3, :3]
    bound = float(np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max())  # (calibrate's pose check hands it over)
    doctor = [_timed(lambda: refuse_mistakes(s.hand, s.eye, s.setup, m, DEFAULT_MIN_KAPPA, True, bound), calls)[0]
              for _ in range(rounds)]
    b = np.array(boot)
    return out, (float(np.median(b[:, 0])), float(np.median(b[:, 1]))), float(np.median(doctor))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m handeye_bench.bench.doctor_study", description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=100, help="datasets per mistake and per noise level")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--timing", type=int, default=0, metavar="ROUNDS",
                    help="only time calibrate (linf-dq, N = 10, bootstrap=0; the default backend and qoco) with and "
                         "without the doctor, side by side (thread CPU and wall, paired per round), and the bootstrap "
                         "apart")
    ap.add_argument("--kinhec-dir", default=None, metavar="DIR",
                    help="a KinHEC smoke folder to read (written there first when it has no index; default: a "
                         "temporary folder)")
    args = ap.parse_args(argv)
    if args.timing:
        load = os.getloadavg()[0]
        rows, (boot_cpu, boot_wall), doctor = timing(args.timing, args.seed)
        for row in rows:
            print(row.line())
        print(f"data doctor alone (refuse_mistakes as calibrate calls it): thread CPU {doctor * 1e6:.0f} us")
        print(f"bootstrap (default {DEFAULT_BOOTSTRAP} resamples, timed apart: calibrate with it minus without): "
              f"thread CPU {boot_cpu * 1e3:.1f} ms, wall {boot_wall * 1e3:.1f} ms")
        print(f"{args.timing} rounds of 5 calls per variant, random order per round; load average {load:.2f} before, "
              f"{os.getloadavg()[0]:.2f} after (1 min, {os.cpu_count()} CPUs)")
        return 0
    global KINHEC_DIR
    KINHEC_DIR = args.kinhec_dir
    print("| mistake (sigma <= 0.05 rad) | datasets | found | named | calibrate refuses |\n|---|---:|---:|---:|---:|")
    for name, n, found, named, refused in detection(args.trials, args.seed):
        print(f"| {name} | {n} | {100 * found / n:.0f} % | {100 * named / n:.0f} % | {100 * refused / n:.0f} % |")
    print("\n| correct data | datasets | false alarms (error) | calibrate refuses | degenerate (kappa_t) | "
          "with a warning |\n|---|---:|---:|---:|---:|---:|")
    for name, n, alarms, refused, degenerate, warned in false_alarms(args.trials, args.seed):
        print(f"| {name} | {n} | {100 * alarms / n:.1f} % | {100 * refused / n:.1f} % | {100 * degenerate / n:.0f} % "
              f"| {100 * warned / n:.0f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
