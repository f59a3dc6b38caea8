"""Conic Benchmark Format (CBF, version 3) files of conic problems: :func:`write` and :func:`read`.

CBF (the format of the CBLIB conic benchmark library, read and written by MOSEK and other solvers) states a
problem as ``min aᵀx + b⁰  s.t.  g = A x + b ∈ K`` over scalar variables x (here all free, ``F``), with K
a product of ``L=`` (zero), ``L+`` (nonnegative), ``Q`` (second-order: g₁ ≥ ‖g₂…‖) and ``QR`` (rotated:
2 g₁ g₂ ≥ ‖g₃…‖², g₁, g₂ ≥ 0) cones, and affine PSD constraints ``G_i = Σ_j x_j H_ij + D_i ⪰ 0``
(``PSDCON``, given by the lower triangles of H_ij (``HCOORD``) and D_i (``DCOORD``), 0-based indices).

This package's :class:`~formulations.conic.ConicProblem` is ``min ½ zᵀPz + cᵀz + offset  s.t.  A z + s = b,
s ∈ K`` with s in zero / nonneg / SOC / PSD cones (PSD rows in the scaled lower-triangle column-major
``svec``, √2 off the diagonal). :func:`write` maps it exactly:

- the slack is g = b − A z: ``ACOORD`` = −A, ``BCOORD`` = b, the cones in their canonical order;
- a PSD block becomes one ``PSDCON`` of side n, with D = smat(b rows) and H_j = −smat(A[:, j] rows)
  (an off-diagonal svec entry is √2 × the matrix entry);
- a QP (P ≠ 0; CBF 3 has no quadratic objective) in conic form, the square completed
  (:func:`qp_objective`): with P = FᵀF (F from P's eigenvalues) and z₀ the least-squares minimiser of the
  objective (P z₀ = −c), ``½zᵀPz + cᵀz + offset = ½‖F(z − z₀)‖² + (c + P z₀)ᵀz + offset − ½z₀ᵀPz₀``
  exactly for any z₀, so the file is ``min t + rᵀz + k  s.t.  (t, 1, F z − F z₀) ∈ QR`` (t ≥ ½‖F(z − z₀)‖²),
  with r = c + P z₀ (roundoff, or c's part outside P's range) and the constant k = offset − ½z₀ᵀPz₀ (≥ 0,
  the unconstrained minimum of a least-squares objective), one more variable t (the last) and one rotated
  cone. Its optimum is the QP's.

  Why the square is completed: the L2 objectives are Σ‖C_i x − d_i‖², whose terms ½zᵀPz, cᵀz and offset are
  each far larger than the optimum when the fit is good. On ``real``'s all-pairs window ``7a697c2b40dd``
  (l2-kron) they are 3.88, −7.76 and 3.88 for an optimum of 6.4e-4. Written as ``min t + cᵀz + offset,
  (t, 1, F z) ∈ QR``, a solver stops at a gap and feasibility relative to the terms it sees (|t + cᵀz| ≈ 3.9),
  which is 6000× the optimum: Clarabel at its defaults read 6.3e-4 relative (4.0e-7 absolute) away from the
  QP's optimum, with t 3.3e-7 above ½‖F z‖² and z 1.5e-4 off. With the square completed the solver controls
  only t ≥ 0 of size optimum − k and k is summed by the writer in double precision (to a few ulp of offset),
  so no cancellation is left to the solver's tolerance.

:func:`read` parses any file of this subset (variables in F / L+ / L- / L= / Q / QR cones, the constraint
cones above in any order and count, PSDCON) back into a ConicProblem (without P: a QP file reads back as
its SOCP form), so that every backend of the package solves the file as written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from handeye_bench.formulations.conic import Cones, ConicProblem
from handeye_bench.formulations.errors import HandEyeError

VERSION = 3
SQRT2 = math.sqrt(2.0)
#: P's eigenvalues below this × the largest are dropped from the factor F (P is PSD; roundoff only).
EIG_CUT = 1e-13
#: |c + P z₀| below this × (|c| + |P| |z₀|) is the roundoff of that sum (64 ulp): written as 0.
ROUNDOFF = 64 * np.finfo(float).eps


@dataclass(frozen=True)
class CBFSize:
    """Size of a written file: scalar variables, scalar constraint rows, PSD constraints, nonzeros."""

    variables: int
    rows: int
    psd: tuple[int, ...]
    nnz: int


def _svec_index(n: int) -> list[tuple[int, int]]:
    """(row, col) with row ≥ col of each svec entry of an n×n block, in column-major lower-triangle order."""
    return [(i, j) for j in range(n) for i in range(j, n)]


def _num(v: float) -> str:
    return repr(float(v))


def factor(P: sp.csc_matrix) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(F, w, V): FᵀF = P with one row of F per kept eigenvalue w of P (eigenvectors V's columns)."""
    w, V = np.linalg.eigh(P.toarray())
    keep = w > EIG_CUT * max(1.0, float(w.max(initial=0.0)))
    w, V = w[keep], V[:, keep]
    return np.sqrt(w)[:, None] * V.T, w, V


@dataclass(frozen=True)
class QPObjective:
    """``½zᵀPz + cᵀz + offset = ½‖F z + g‖² + rᵀz + k`` (module docstring): the rotated cone's rows F, g,
    the linear term r and the constant k."""

    F: np.ndarray
    g: np.ndarray
    r: np.ndarray
    k: float


def qp_objective(P: sp.csc_matrix, c: np.ndarray, offset: float) -> QPObjective:
    """The QP objective with its square completed about z₀ = −P⁺c (module docstring). The identity holds for
    any z₀, so an inexact z₀ (ill-conditioned P) costs nothing but a larger r."""
    F, w, V = factor(P)
    z0 = -(V @ ((V.T @ c) / w))
    Pz0 = P @ z0
    r = c + Pz0
    # entries at the roundoff of that sum are noise, not a linear term (dropping them moves the objective by
    # ~1e-14 ‖z‖₁); c's part outside P's range stays
    r[np.abs(r) <= ROUNDOFF * (np.abs(c) + abs(P) @ np.abs(z0))] = 0.0
    return QPObjective(F, -(F @ z0), r, float(offset - 0.5 * float(z0 @ Pz0)))


def to_text(problem: ConicProblem, comment: str = "") -> tuple[str, CBFSize]:
    """The CBF text of ``problem`` and its size (module docstring)."""
    cones = problem.cones
    A = sp.csr_matrix(problem.A)
    b = np.asarray(problem.b, dtype=float)
    c = np.asarray(problem.c, dtype=float)
    n = problem.n
    quad = problem.P is not None and problem.P.nnz > 0
    offset = float(problem.offset)
    if quad:
        q = qp_objective(problem.P, c, offset)
        F, c, offset = q.F, q.r, q.k
    scalar_rows = cones.psd_start
    G = -A[:scalar_rows]  # g = -A z + b on the zero / nonneg / SOC rows
    gb = b[:scalar_rows]
    con = [("L=", cones.zero), ("L+", cones.nonneg), *(("Q", k) for k in cones.soc)]
    nvar = n
    if quad:
        # (t, 1, F z + g) ∈ QR with t the new last variable
        r = F.shape[0]
        rows_t = sp.csr_matrix(([1.0], ([0], [n])), shape=(1, n + 1))
        rows_1 = sp.csr_matrix((1, n + 1))
        rows_F = sp.hstack([sp.csr_matrix(F), sp.csr_matrix((r, 1))], format="csr")
        G = sp.vstack([sp.hstack([G, sp.csr_matrix((G.shape[0], 1))]), rows_t, rows_1, rows_F], format="csr")
        gb = np.concatenate([gb, [0.0, 1.0], q.g])
        con.append(("QR", r + 2))
        nvar = n + 1
        c = np.concatenate([c, [1.0]])
    con = [(k, d) for k, d in con if d > 0]
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines += ["VER", str(VERSION), "", "OBJSENSE", "MIN", "", "VAR", f"{nvar} 1", f"F {nvar}", ""]
    if cones.psd:
        lines += ["PSDCON", str(len(cones.psd)), *(str(k) for k in cones.psd), ""]
    if con:
        lines += ["CON", f"{G.shape[0]} {len(con)}", *(f"{k} {d}" for k, d in con), ""]
    obj = [(j, v) for j, v in enumerate(c) if v != 0.0]
    if obj:
        lines += ["OBJACOORD", str(len(obj)), *(f"{j} {_num(v)}" for j, v in obj), ""]
    if offset != 0.0:
        lines += ["OBJBCOORD", _num(offset), ""]
    G = G.tocoo()
    keep = G.data != 0.0
    if keep.any():
        lines += ["ACOORD", str(int(keep.sum())),
                  *(f"{i} {j} {_num(v)}" for i, j, v in zip(G.row[keep], G.col[keep], G.data[keep], strict=True)),
                  ""]
    bco = [(i, v) for i, v in enumerate(gb) if v != 0.0]
    if bco:
        lines += ["BCOORD", str(len(bco)), *(f"{i} {_num(v)}" for i, v in bco), ""]
    nnz = int(keep.sum())
    if cones.psd:
        h, d = [], []
        start = cones.psd_start
        Acsr = sp.csr_matrix(problem.A)
        for k, side in enumerate(cones.psd):
            for off, (i, j) in enumerate(_svec_index(side)):
                row = start + off
                scale = 1.0 if i == j else 1.0 / SQRT2
                lo, hi = Acsr.indptr[row], Acsr.indptr[row + 1]
                for col, v in zip(Acsr.indices[lo:hi], Acsr.data[lo:hi], strict=True):
                    if v != 0.0:
                        h.append(f"{k} {col} {i} {j} {_num(-v * scale)}")
                if b[row] != 0.0:
                    d.append(f"{k} {i} {j} {_num(b[row] * scale)}")
            start += side * (side + 1) // 2
        if h:
            lines += ["HCOORD", str(len(h)), *h, ""]
        if d:
            lines += ["DCOORD", str(len(d)), *d, ""]
        nnz += len(h)
    return "\n".join(lines), CBFSize(nvar, G.shape[0], tuple(cones.psd), nnz)


def write(problem: ConicProblem, path: str | Path, comment: str = "") -> CBFSize:
    """Write ``problem`` as a CBF file; returns its size."""
    text, size = to_text(problem, comment)
    Path(path).write_text(text, encoding="ascii")
    return size


# --- reading ----------------------------------------------------------------------------------------------

_VAR_CONES = ("F", "L+", "L-", "L=", "Q", "QR")
_CON_CONES = ("F", "L+", "L-", "L=", "Q", "QR")


class _Lines:
    def __init__(self, text: str, where: str):
        self.items = [(k + 1, ln.strip()) for k, ln in enumerate(text.splitlines())
                      if ln.strip() and not ln.lstrip().startswith("#")]
        self.pos, self.where = 0, where

    def next(self) -> tuple[int, str]:
        if self.pos >= len(self.items):
            raise HandEyeError(f"{self.where}: unexpected end of file")
        self.pos += 1
        return self.items[self.pos - 1]

    def done(self) -> bool:
        return self.pos >= len(self.items)

    def ints(self, count: int) -> list[int]:
        no, line = self.next()
        parts = line.split()
        try:
            if len(parts) != count:
                raise ValueError
            return [int(p) for p in parts]
        except ValueError:
            raise HandEyeError(f"{self.where}:{no}: expected {count} integer(s), got {line!r}") from None

    def entries(self, ints: int) -> tuple[list[int], float]:
        no, line = self.next()
        parts = line.split()
        try:
            if len(parts) != ints + 1:
                raise ValueError
            return [int(p) for p in parts[:ints]], float(parts[ints])
        except ValueError:
            raise HandEyeError(f"{self.where}:{no}: expected {ints} index(es) and a value, got {line!r}") from None

    def cones(self, known: tuple[str, ...]) -> tuple[int, list[tuple[str, int]]]:
        total, k = self.ints(2)
        out = []
        for _ in range(k):
            no, line = self.next()
            parts = line.split()
            if len(parts) != 2 or parts[0] not in known or not parts[1].isdigit():
                raise HandEyeError(f"{self.where}:{no}: expected a cone ({', '.join(known)}) and its size, "
                                   f"got {line!r}")
            out.append((parts[0], int(parts[1])))
        if sum(d for _, d in out) != total:
            raise HandEyeError(f"{self.where}: cone sizes add up to {sum(d for _, d in out)}, not {total}")
        return total, out


def parse(text: str, where: str = "<cbf>") -> ConicProblem:
    """A ConicProblem of a CBF text (module docstring); HandEyeError naming the line on bad input."""
    L = _Lines(text, where)
    sense, nvar, var_cones, ncon, con_cones, psd = None, None, [], 0, [], []
    obj, obj_b = {}, 0.0
    A, B, H, D = [], {}, [], []
    version = None
    while not L.done():
        no, key = L.next()
        if key == "VER":
            version = L.ints(1)[0]
            if version > 3:
                raise HandEyeError(f"{where}:{no}: CBF version {version}: this reader takes versions 1-3")
        elif key == "OBJSENSE":
            _, sense = L.next()
            if sense not in ("MIN", "MAX"):
                raise HandEyeError(f"{where}:{no}: OBJSENSE must be MIN or MAX, got {sense!r}")
        elif key == "VAR":
            nvar, var_cones = L.cones(_VAR_CONES)
        elif key == "CON":
            ncon, con_cones = L.cones(_CON_CONES)
        elif key == "PSDCON":
            psd = [L.ints(1)[0] for _ in range(L.ints(1)[0])]
        elif key == "OBJACOORD":
            for _ in range(L.ints(1)[0]):
                (j,), v = L.entries(1)
                obj[j] = obj.get(j, 0.0) + v
        elif key == "OBJBCOORD":
            no2, line = L.next()
            try:
                obj_b = float(line)
            except ValueError:
                raise HandEyeError(f"{where}:{no2}: OBJBCOORD: not a number: {line!r}") from None
        elif key == "ACOORD":
            A += [L.entries(2) for _ in range(L.ints(1)[0])]
        elif key == "BCOORD":
            for _ in range(L.ints(1)[0]):
                (i,), v = L.entries(1)
                B[i] = B.get(i, 0.0) + v
        elif key == "HCOORD":
            H += [L.entries(4) for _ in range(L.ints(1)[0])]
        elif key == "DCOORD":
            D += [L.entries(3) for _ in range(L.ints(1)[0])]
        else:
            raise HandEyeError(f"{where}:{no}: keyword {key!r} is not read here (CBF subset: VER, OBJSENSE, VAR, "
                               "CON, PSDCON, OBJACOORD, OBJBCOORD, ACOORD, BCOORD, HCOORD, DCOORD)")
    if version is None or sense is None or nvar is None:
        raise HandEyeError(f"{where}: VER, OBJSENSE and VAR are required")
    n = nvar
    for (i, j), _ in A:
        if not (0 <= i < ncon and 0 <= j < n):
            raise HandEyeError(f"{where}: ACOORD entry ({i}, {j}) outside {ncon} × {n}")
    # every block (constraint rows, variable cones, PSD constraints) as rows of g = G x + h ∈ cone
    Gc = sp.csr_matrix(([v for _, v in A], ([i for (i, _), _ in A], [j for (_, j), _ in A])), shape=(ncon, n))
    hc = np.zeros(ncon)
    for i, v in B.items():
        if not 0 <= i < ncon:
            raise HandEyeError(f"{where}: BCOORD row {i} outside {ncon} rows")
        hc[i] = v
    blocks: list[tuple[str, sp.csr_matrix, np.ndarray]] = []
    start = 0
    for kind, d in con_cones:
        blocks.append((kind, Gc[start:start + d], hc[start:start + d]))
        start += d
    start = 0
    for kind, d in var_cones:
        if kind != "F":
            Id = sp.csr_matrix((np.ones(d), (np.arange(d), np.arange(start, start + d))), shape=(d, n))
            blocks.append((kind, Id, np.zeros(d)))
        start += d
    rows: dict[str, list] = {"zero": [], "nonneg": [], "soc": []}
    soc_sizes: list[int] = []
    for kind, G, h in blocks:
        G = sp.csr_matrix(G)
        if kind == "F":
            continue
        if kind == "L=":
            rows["zero"].append((G, h))
        elif kind == "L+":
            rows["nonneg"].append((G, h))
        elif kind == "L-":
            rows["nonneg"].append((-G, -h))
        elif kind == "Q":
            rows["soc"].append((G, h))
            soc_sizes.append(G.shape[0])
        elif kind == "QR":  # (u, v, w) ∈ QR  ⟺  ((u+v)/√2, (u−v)/√2, w) ∈ Q
            T = sp.identity(G.shape[0], format="lil")
            T[0, 0], T[0, 1], T[1, 0], T[1, 1] = 1 / SQRT2, 1 / SQRT2, 1 / SQRT2, -1 / SQRT2
            T = sp.csr_matrix(T)
            rows["soc"].append((T @ G, T @ h))
            soc_sizes.append(G.shape[0])
    # PSD constraints: svec(G_i) = svec(Σ x_j H_ij + D_i) ∈ PSD
    psd_G, psd_h = [], []
    for k, side in enumerate(psd):
        index = {ij: r for r, ij in enumerate(_svec_index(side))}
        m = len(index)
        rr, cc, vv = [], [], []
        h = np.zeros(m)
        for (ci, j, a, bb), v in H:
            if ci != k:
                continue
            i_, j_ = max(a, bb), min(a, bb)
            if (i_, j_) not in index or not 0 <= j < n:
                raise HandEyeError(f"{where}: HCOORD entry ({ci}, {j}, {a}, {bb}) outside PSDCON {k} of side {side}")
            rr.append(index[(i_, j_)])
            cc.append(j)
            vv.append(v * (1.0 if i_ == j_ else SQRT2))
        for (ci, a, bb), v in D:
            if ci != k:
                continue
            i_, j_ = max(a, bb), min(a, bb)
            if (i_, j_) not in index:
                raise HandEyeError(f"{where}: DCOORD entry ({ci}, {a}, {bb}) outside PSDCON {k} of side {side}")
            h[index[(i_, j_)]] += v * (1.0 if i_ == j_ else SQRT2)
        psd_G.append(sp.csr_matrix((vv, (rr, cc)), shape=(m, n)))
        psd_h.append(h)
    parts = [*rows["zero"], *rows["nonneg"], *rows["soc"], *zip(psd_G, psd_h, strict=True)]
    if not parts:
        raise HandEyeError(f"{where}: no constraints")
    G = sp.vstack([g for g, _ in parts], format="csc")
    h = np.concatenate([hh for _, hh in parts])
    c = np.zeros(n)
    for j, v in obj.items():
        if not 0 <= j < n:
            raise HandEyeError(f"{where}: OBJACOORD variable {j} outside {n}")
        c[j] = v
    if sense == "MAX":
        c, obj_b = -c, -obj_b
    cones = Cones(zero=sum(g.shape[0] for g, _ in rows["zero"]), nonneg=sum(g.shape[0] for g, _ in rows["nonneg"]),
                  soc=tuple(soc_sizes), psd=tuple(psd))
    # g = G x + h ∈ K  ⟺  (−G) x + s = h, s ∈ K
    return ConicProblem(c, -G, h, cones, offset=obj_b)


def read(path: str | Path) -> ConicProblem:
    """The ConicProblem of a CBF file (a MAX problem is returned as the MIN of its negation)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="ascii")
    except (OSError, UnicodeDecodeError) as exc:
        raise HandEyeError(f"{p}: cannot read the CBF file ({exc})") from None
    return parse(text, str(p))
