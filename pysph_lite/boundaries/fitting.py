"""The weighted least-squares fit around surface points, compiled for one dimension and degree.

:class:`~pysph_lite.boundaries.walls.ExtrapolatedWall` continues the fluid
velocity into a wall, and :func:`pysph_lite.sampling.fit_at` evaluates fields
at arbitrary points, with the same fit. Around a point ``s`` (a *foot*) the
fluid particles ``f`` within the fit radius get the weights
``w_f = W(|x_f - s|, h_fit)`` (the kernel with its support stretched to the
radius) and the monomials ``φ(q_f)`` of ``q_f = (x_f - s)/h``: every
monomial of degree 1..``order`` (constrained form: the value at ``s`` is
imposed) or 0..``order`` (free form). With the moment matrix
``A = Σ_f w φ φᵀ`` and ``b = Σ_f w φ (v_f - v_s)``, the fitted field at a
point ``x`` with ``q = (x - s)/h`` is ``v_s + φ(q)ᵀ A⁻¹ b`` and its gradient
``∇φ(q)ᵀ A⁻¹ b / h``.

:func:`fit_function` generates, for a dimension, degree and form, one
compiled function ``fit`` doing all of a foot's work that depends on
positions only: the pairs' ``q``, weights and ``w φ``; each foot's Cholesky
factor of ``A``; and, for each evaluation point, ``y = A⁻¹ φ(q)`` and
``Y = A⁻¹ ∇φ(q)``. The fitted value is then ``v_s + yᵀ b`` and the gradient
``Yᵀ b / h``: the per-step work on the velocities is a few dot products
(:func:`foot_moments`). The monomials are written out in the generated
source and the kernel is the compiled shape of the simulation's kernel.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from functools import cache
from typing import Any

import numba as nb
import numpy as np

from ..pipeline import codegen

_jit = nb.njit(cache=True, nogil=True, error_model="numpy")


def monomial_exponents(dim: int, order: int, constant: bool = False) -> list[tuple[int, ...]]:
    """Exponents of the monomials of degree 1..``order`` (0..``order`` with ``constant``) in
    ``dim`` variables, by degree, then descending."""
    low = 0 if constant else 1
    exps = [e for e in itertools.product(range(order + 1), repeat=dim)
            if low <= sum(e) <= order]
    exps.sort(key=lambda e: (sum(e), tuple(-k for k in e)))
    return exps


def _monomial(e: tuple[int, ...]) -> str:
    factors = [f"q{k}" for k, n in enumerate(e) for _ in range(n)]
    return " * ".join(factors) if factors else "1.0"


def _derivative(e: tuple[int, ...], c: int) -> str:
    if e[c] == 0:
        return "0.0"
    lower = tuple(n - 1 if k == c else n for k, n in enumerate(e))
    term = _monomial(lower)
    return term if e[c] == 1 else f"{e[c]}.0 * {term}"


def fit_source(dim: int, order: int, constant: bool, backend: str) -> str:
    """Source of the module :func:`fit_function` loads (see the module docstring)."""
    exps = monomial_exponents(dim, order, constant)
    nb_ = len(exps)
    jit = ("_fit_jit = _nb.njit(cache=True, fastmath=set(_FASTMATH), nogil=True, "
           "error_model='numpy')" if backend == "numba" else "_fit_jit = _jit")
    ind = "        "
    lines = [
        codegen.header(f"least-squares fit around surface points, {dim}-D, degree {order}, "
                       f"{'free' if constant else 'constrained'}", backend),
        '_shape = _inner(_inject["shape"])',
        '_cholesky = _inject["cholesky"]',
        jit,
        "",
        "",
        "@_fit_jit",
        "def fit(k, f, x, feet, box_len, inv_h, inv_hf, s_f, q_max, w_in, nfeet, qw, foot_of):",
        "    P = k.shape[0]",
        "    nw = qw.shape[0]",
        f"    wphi = np.empty((P, {nb_}))",
        "    weight = np.empty(P)",
        f"    q = np.empty((P, {dim}))",
        "    ok = np.empty(nfeet, dtype=np.bool_)",
        "    counts = np.empty(nfeet, dtype=np.int64)",
        f"    y = np.empty((nw, {nb_}))",
        f"    Y = np.empty((nw, {nb_}, {dim}))",
        f"    A = np.empty((nfeet, {nb_}, {nb_}))",
        "    fit_into(k, f, x, feet, box_len, inv_h, inv_hf, s_f, q_max, w_in, qw, foot_of,",
        "             wphi, weight, q, ok, counts, y, Y, A)",
        "    return wphi, weight, q, ok, counts, y, Y, A",
        "",
        "",
        "@_fit_jit",
        "def fit_into(k, f, x, feet, box_len, inv_h, inv_hf, s_f, q_max, w_in, qw, foot_of,",
        "             wphi, weight, q, ok, counts, y, Y, A):",
        "    # Writes (wphi, weight, q, ok, counts, y, Y, A), shaped as fit makes them;",
        "    # returns the number of feet with fewer fluid particles than coefficients.",
        "    given = w_in.shape[0] > 0",
        "    P = k.shape[0]",
        "    nfeet = counts.shape[0]",
        "    counts[:] = 0",
        "    A[...] = 0.0",
        "    for p in range(P):",
        "        a = k[p]",
        "        fp = f[p]",
        "        r2 = 0.0",
    ]
    for c in range(dim):
        lines += [
            f"{ind}t = x[fp, {c}] - feet[a, {c}]",
            f"{ind}L = box_len[{c}]",
            f"{ind}if L > 0.0:",
            f"{ind}    if t > 0.5 * L:",
            f"{ind}        t -= L",
            f"{ind}    elif t < -0.5 * L:",
            f"{ind}        t += L",
            f"{ind}r2 += t * t",
            f"{ind}q{c} = t * inv_h",
            f"{ind}q[p, {c}] = q{c}",
        ]
    lines += [
        f"{ind}if given:",
        f"{ind}    w = w_in[p]",
        f"{ind}else:",
        f"{ind}    qq = np.sqrt(r2) * inv_hf",
        f"{ind}    w = s_f * _shape(qq)[0] if qq < q_max else 0.0",
        f"{ind}weight[p] = w",
        f"{ind}if w > 0.0:",
        f"{ind}    counts[a] += 1",
    ]
    lines += [f"{ind}p{r} = {_monomial(e)}" for r, e in enumerate(exps)]
    lines += [f"{ind}wp{r} = w * p{r}" for r in range(nb_)]
    lines += [f"{ind}wphi[p, {r}] = wp{r}" for r in range(nb_)]
    lines += [f"{ind}A[a, {r}, {c}] += wp{r} * p{c}"
              for r in range(nb_) for c in range(r, nb_)]
    lines += [
        "    short = 0",
        "    for a in range(nfeet):",
        f"        ok[a] = counts[a] >= {nb_} and _cholesky(A[a])",
        f"        if counts[a] < {nb_}:",
        "            short += 1",
        "    nw = qw.shape[0]",
        "    y[...] = 0.0",
        "    Y[...] = 0.0",
        f"    rhs = np.empty(({nb_}, {1 + dim}))",
        "    for m in range(nw):",
        "        a = foot_of[m]",
        "        if not ok[a]:",
        "            continue",
    ]
    lines += [f"{ind}q{c} = qw[m, {c}]" for c in range(dim)]
    for r, e in enumerate(exps):
        lines.append(f"{ind}rhs[{r}, 0] = {_monomial(e)}")
        lines += [f"{ind}rhs[{r}, {1 + c}] = {_derivative(e, c)}" for c in range(dim)]
    lines += [
        "        Lf = A[a]",
        f"        for c in range({1 + dim}):",
        f"            for i in range({nb_}):",
        "                t = rhs[i, c]",
        "                for j in range(i):",
        "                    t -= Lf[i, j] * rhs[j, c]",
        "                rhs[i, c] = t / Lf[i, i]",
        f"            for i in range({nb_ - 1}, -1, -1):",
        "                t = rhs[i, c]",
        f"                for j in range(i + 1, {nb_}):",
        "                    t -= Lf[j, i] * rhs[j, c]",
        "                rhs[i, c] = t / Lf[i, i]",
        f"        for r in range({nb_}):",
        "            y[m, r] = rhs[r, 0]",
        f"            for c in range({dim}):",
        "                Y[m, r, c] = rhs[r, 1 + c]",
        "    return short",
        "",
    ]
    return "\n".join(lines)


@_jit
def cholesky(A):
    """In place: the lower Cholesky factor of the symmetric matrix whose upper triangle ``A``
    holds; False if it is not positive definite (too few or degenerate points)."""
    n = A.shape[0]
    for r in range(n):
        for c in range(r):
            A[r, c] = A[c, r]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        A[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= A[i, k] * A[j, k]
            A[i, j] = t / A[j, j]
    return True


@cache
def _fit_module(dim: int, order: int, constant: bool, shape: Callable[..., object],
                backend: str) -> object:
    return codegen.load(fit_source(dim, order, constant, backend),
                        {"shape": shape, "cholesky": cholesky},
                        tag=f"wallfit{dim}d{order}{'c' if constant else ''}")


def _no_shape(q: float) -> tuple[float, float]:  # pragma: no cover - never called
    return 0.0, 0.0


def fit_function(dim: int, order: int, kernel: Any, constant: bool = False,
                 into: bool = False) -> Callable[..., Any]:
    """The compiled ``fit`` for ``dim``, polynomial degree ``order`` and ``kernel``
    (with ``into``: ``fit_into``, below).

    ``fit(k, f, x, feet, box_len, inv_h, inv_hf, s_f, q_max, w_in, nfeet, qw, foot_of)``:
    pairs ``(k[p], f[p])`` of foot and fluid particle, positions ``x``, foot positions
    ``feet`` (nfeet, d), periodic lengths ``box_len`` (0: not periodic), ``1/h``; the fit
    kernel's ``1/h_fit``, ``σ/h_fit^d`` and support ``q_max``, or the weights ``w_in`` per
    pair if not empty; and the evaluation points as ``qw = (x_w - s)/h`` with their feet
    ``foot_of``. Returns ``(wphi, weight, q, ok, counts, y, Y, A)`` (module docstring),
    ``A`` holding the Cholesky factors of the normal matrices.
    ``fit_into(k, f, x, feet, box_len, inv_h, inv_hf, s_f, q_max, w_in, qw, foot_of, wphi,
    weight, q, ok, counts, y, Y, A)`` writes the same arrays into the ones given (shaped
    as ``fit`` makes them), for a caller that fits at every step, and returns the number of
    feet with fewer fluid particles in reach than the fit has coefficients.
    A kernel without a compiled shape (see :meth:`Kernel.compiled_shape
    <pysph_lite.kernels.base.Kernel.compiled_shape>`) passes its weights in ``w_in``.
    """
    shape = kernel.compiled_shape()
    mod = _fit_module(dim, order, constant, shape or _no_shape, "numba")
    return mod.fit_into if into else mod.fit  # type: ignore[attr-defined]


def fit_weights(kernel: Any, k: np.ndarray, f: np.ndarray, x: np.ndarray, feet: np.ndarray,
                box_len: np.ndarray, h_fit: float) -> np.ndarray:
    """``w_in`` for :func:`fit_function`: the weights from the kernel's numpy methods (a kernel
    without a compiled shape); empty when the compiled fit computes them itself."""
    if kernel.compiled_shape() is not None:
        return np.zeros(0)
    dx = x[f] - feet[k]
    per = box_len > 0
    dx[:, per] -= box_len[per] * np.round(dx[:, per] / box_len[per])
    return np.ascontiguousarray(kernel.W(np.linalg.norm(dx, axis=1), h_fit), dtype=float)


@_jit
def foot_moments(k, f, wphi, v, v_wall, nfeet):
    """``b[a, r, c] = Σ_f w φ_r (v_f - v_wall)_c`` per foot ``a`` (``v_wall`` (nfeet, d): the
    imposed value at each foot; zero for the free form)."""
    b = np.empty((nfeet, wphi.shape[1], v.shape[1]))
    foot_moments_into(k, f, wphi, v, v_wall, b)
    return b


@_jit
def foot_moments_into(k, f, wphi, v, v_wall, b):
    """:func:`foot_moments` written into ``b`` (nfeet, nb, d), which it overwrites."""
    P, nb_ = wphi.shape
    d = v.shape[1]
    b[...] = 0.0
    for p in range(P):
        a = k[p]
        for c in range(d):
            dv = v[f[p], c] - v_wall[a, c]
            for r in range(nb_):
                b[a, r, c] += wphi[p, r] * dv


__all__ = ["cholesky", "fit_function", "fit_source", "fit_weights", "foot_moments",
           "foot_moments_into", "monomial_exponents"]
