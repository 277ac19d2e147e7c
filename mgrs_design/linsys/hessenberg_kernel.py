"""Compiled (numba) resolvent of an upper Hessenberg matrix: ``Ct (s_k I - H)^-1 Bt``.

For an upper Hessenberg ``H`` the matrix ``M = s I - H`` has one nonzero below its diagonal
per column, so Gaussian elimination with partial pivoting only ever compares and swaps two
adjacent rows, ``M = P L U`` in ``O(n^2)`` per point instead of the ``O(n^3)`` of a dense LU.
The pivot is the larger of the two candidates by ``|re| + |im|`` (ties keep the diagonal),
the choice LAPACK's ``zgetrf`` (``izamax``) makes on the same matrix: the same factorization
up to rounding, backward stable like it (growth factor at most ``n`` for Hessenberg ``M``).

The solve is from the left, ``W = R M^-1`` for the few rows of ``R`` (``r x n``): each row of
``U`` is final as soon as its elimination step is done, so ``V U = R`` is solved by forward
substitution in the same sweep (``U`` is never stored), then ``W = V L^-1 P^T`` is applied
backwards from the ``n - 1`` multipliers and swaps; ``O(n^2 (1 + r))`` per point, ``O(n r)``
memory. The response is then ``W S`` for the ``n x q`` right factor ``S``.

:func:`hessenberg_resolvent` (the array-level entry) picks the side with fewer rows: ``R = Ct,
S = Bt`` (``r = p``), or the transposed system ``(s I - H)^T``, reversed so that it is again
upper Hessenberg (``J (s I - H)^T J = s I - J H^T J``, ``J`` the reversal), with ``R = Bt^T J,
S = J Ct^T`` (``r = m``), whose ``(m x p)`` product is the transposed response.
:func:`hessenberg_rows` returns the rows ``W`` for every point and :func:`hessenberg_apply`
accumulates ``W S`` (both in a fixed order, so rows kept and applied later give the same bits
as rows applied at once). A point where a pivot is exactly zero (``s_k`` an eigenvalue of ``H``
in floating point, as for LAPACK's singular ``U``) gives ``inf`` in every entry of ``out[k]``.

Compiled with ``cache=True`` (in ``__pycache__`` beside this file, or numba's user cache when
that is read-only) and without ``fastmath`` (no reassociation, no fused multiply-add).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["hessenberg_rows", "hessenberg_apply", "hessenberg_resolvent", "reversed_transpose"]


@njit(cache=True)
def _left_solve(H, R, s, Zr, Zi, wr, wi, lam, swap):
    """``Z = R (s I - H)^-1`` (real part ``Zr``, imaginary ``Zi``, shape (r, n)); ``wr, wi``
    (n,), ``lam`` (n,) complex and ``swap`` (n,) bool are scratch. False on a zero pivot.

    The inner loops run over views that start at index 0 (numba then drops its negative-index
    handling and LLVM vectorizes them)."""
    n = H.shape[0]
    r = R.shape[0]
    if n == 0:
        return True
    for a in range(r):
        for c in range(n):
            Zr[a, c] = R[a, c]
            Zi[a, c] = 0.0
    for c in range(n):                            # the working row: row 0 of s I - H
        wr[c] = -H[0, c]
        wi[c] = 0.0
    wr[0] += s.real
    wi[0] += s.imag
    for j in range(n - 1):
        a_r = wr[j]
        a_i = wi[j]
        b = -H[j + 1, j]                          # the only candidate below the diagonal
        dr = s.real - H[j + 1, j + 1]             # row j+1's diagonal, s - h
        di = s.imag
        h = H[j + 1, j + 2:]                      # row j+1 right of its diagonal, negated
        xr = wr[j + 2:]                           # the working row right of column j+1
        xi = wi[j + 2:]
        tail = n - j - 2
        if abs(b) > abs(a_r) + abs(a_i):          # pivot: row j+1 of s I - H (real off-diagonal)
            swap[j] = True
            ln = complex(a_r, a_i) / b
            lam[j] = ln
            lr = ln.real
            li = ln.imag
            for a in range(r):                    # V[:, j], then the rest of R - V U[:j+1]
                vr = Zr[a, j] / b
                vi = Zi[a, j] / b
                Zr[a, j] = vr
                Zi[a, j] = vi
                Zr[a, j + 1] -= vr * dr - vi * di
                Zi[a, j + 1] -= vr * di + vi * dr
                zr = Zr[a, j + 2:]
                zi = Zi[a, j + 2:]
                for c in range(tail):             # - v * (-h)
                    zr[c] += vr * h[c]
                    zi[c] += vi * h[c]
            yr = wr[j + 1]                        # new working row: w - lam * row j+1
            yi = wi[j + 1]
            wr[j + 1] = yr - (lr * dr - li * di)
            wi[j + 1] = yi - (lr * di + li * dr)
            for c in range(tail):
                xr[c] += lr * h[c]
                xi[c] += li * h[c]
        else:                                     # pivot: the working row
            if a_r == 0.0 and a_i == 0.0:
                return False                      # both candidates zero: U[j, j] = 0
            swap[j] = False
            piv = complex(a_r, a_i)
            ln = b / piv
            lam[j] = ln
            lr = ln.real
            li = ln.imag
            yr = wr[j + 1]
            yi = wi[j + 1]
            for a in range(r):
                v = complex(Zr[a, j], Zi[a, j]) / piv
                vr = v.real
                vi = v.imag
                Zr[a, j] = vr
                Zi[a, j] = vi
                Zr[a, j + 1] -= vr * yr - vi * yi
                Zi[a, j + 1] -= vr * yi + vi * yr
                zr = Zr[a, j + 2:]
                zi = Zi[a, j + 2:]
                for c in range(tail):
                    zr[c] -= vr * xr[c] - vi * xi[c]
                    zi[c] -= vr * xi[c] + vi * xr[c]
            wr[j + 1] = dr - (lr * yr - li * yi)  # new working row: row j+1 - lam * w
            wi[j + 1] = di - (lr * yi + li * yr)
            for c in range(tail):
                x_r = xr[c]
                x_i = xi[c]
                xr[c] = -h[c] - (lr * x_r - li * x_i)
                xi[c] = -(lr * x_i + li * x_r)
    last = n - 1
    if wr[last] == 0.0 and wi[last] == 0.0:
        return False
    piv = complex(wr[last], wi[last])
    for a in range(r):
        v = complex(Zr[a, last], Zi[a, last]) / piv
        Zr[a, last] = v.real
        Zi[a, last] = v.imag
    for j in range(n - 2, -1, -1):                # W = V E_{n-2} S_{n-2} ... E_0 S_0
        lr = lam[j].real
        li = lam[j].imag
        for a in range(r):
            yr = Zr[a, j + 1]
            yi = Zi[a, j + 1]
            Zr[a, j] -= lr * yr - li * yi
            Zi[a, j] -= lr * yi + li * yr
            if swap[j]:
                Zr[a, j + 1] = Zr[a, j]
                Zi[a, j + 1] = Zi[a, j]
                Zr[a, j] = yr
                Zi[a, j] = yi
    return True


@njit(cache=True)
def _apply_point(Zr, Zi, S, ok, out, acc_r, acc_i, transpose):
    """``out += Z S`` (``S`` shape (n, q)), transposed when ``transpose``; ``inf`` everywhere
    when not ``ok``. ``acc_r, acc_i`` (q,) are scratch; each entry is summed over ``j`` in
    order."""
    r, n = Zr.shape
    q = S.shape[1]
    if not ok:
        for i in range(out.shape[0]):
            for c in range(out.shape[1]):
                out[i, c] = np.inf
        return
    for a in range(r):
        for c in range(q):
            acc_r[c] = 0.0
            acc_i[c] = 0.0
        for j in range(n):
            zr = Zr[a, j]
            zi = Zi[a, j]
            sj = S[j]
            for c in range(q):
                acc_r[c] += zr * sj[c]
                acc_i[c] += zi * sj[c]
        for c in range(q):
            if transpose:
                out[c, a] += complex(acc_r[c], acc_i[c])
            else:
                out[a, c] += complex(acc_r[c], acc_i[c])


@njit(cache=True)
def hessenberg_rows(H, R, s, Wr, Wi, ok):
    """``W[k] = R (s[k] I - H)^-1`` for every point; ``ok[k]`` False on a zero pivot.

    Parameters
    ----------
    H : ndarray, shape (n, n), float64, C-contiguous
        Upper Hessenberg (entries below the first subdiagonal are not read).
    R : ndarray, shape (r, n), float64
    s : ndarray, shape (K,), complex128
    Wr, Wi : ndarray, shape (K, r, n), float64
        Output: the real and imaginary parts of ``W``.
    ok : ndarray, shape (K,), bool
        Output.
    """
    n = H.shape[0]
    wr = np.empty(n)
    wi = np.empty(n)
    lam = np.empty(n, dtype=np.complex128)
    swap = np.empty(n, dtype=np.bool_)
    for k in range(s.shape[0]):
        ok[k] = _left_solve(H, R, s[k], Wr[k], Wi[k], wr, wi, lam, swap)


@njit(cache=True)
def hessenberg_apply(Wr, Wi, S, ok, out, transpose):
    """``out[k] += W[k] S`` (``S`` shape (n, q), float64, C-contiguous), or ``out[k] +=
    (W[k] S)^T`` when ``transpose``, for every point with ``ok[k]``; ``out[k] = inf`` where
    not ``ok[k]``."""
    q = S.shape[1]
    acc_r = np.empty(q)
    acc_i = np.empty(q)
    for k in range(Wr.shape[0]):
        _apply_point(Wr[k], Wi[k], S, ok[k], out[k], acc_r, acc_i, transpose)


@njit(cache=True)
def _resolvent(H, R, S, s, out, transpose):
    n = H.shape[0]
    r = R.shape[0]
    acc_r = np.empty(S.shape[1])
    acc_i = np.empty(S.shape[1])
    Zr = np.empty((r, n))
    Zi = np.empty((r, n))
    wr = np.empty(n)
    wi = np.empty(n)
    lam = np.empty(n, dtype=np.complex128)
    swap = np.empty(n, dtype=np.bool_)
    for k in range(s.shape[0]):
        ok = _left_solve(H, R, s[k], Zr, Zi, wr, wi, lam, swap)
        _apply_point(Zr, Zi, S, ok, out[k], acc_r, acc_i, transpose)


def reversed_transpose(H, Bt, Ct):
    """The transposed, reversed system of ``(H, Bt, Ct)``: ``(J H^T J, J Ct^T, Bt^T J)``,
    C-contiguous float64; its response at each point is the transpose of the original's."""
    f = lambda a: np.ascontiguousarray(a, dtype=np.float64)   # noqa: E731
    return f(H[::-1, ::-1].T), f(Ct[:, ::-1].T), f(Bt[::-1, :].T)


def hessenberg_resolvent(H, Bt, Ct, s, out) -> None:
    """``out[k] += Ct (s_k I - H)^-1 Bt`` for every point, solved on the side with fewer rows.

    Parameters
    ----------
    H : ndarray, shape (n, n), real
        Upper Hessenberg (entries below the first subdiagonal are not read).
    Bt : ndarray, shape (n, m), real
    Ct : ndarray, shape (p, n), real
    s : ndarray, shape (K,), complex
    out : ndarray, shape (K, p, m), complex128
        Accumulated into; ``inf`` in every entry of ``out[k]`` at a point on a pole.
    """
    s = np.ascontiguousarray(s, dtype=np.complex128)
    if Bt.shape[1] <= Ct.shape[0]:          # rows of Bt^T J: the transposed system
        Hr, Br, Cr = reversed_transpose(H, Bt, Ct)
        _resolvent(Hr, Cr, Br, s, out, True)
    else:
        f = lambda a: np.ascontiguousarray(a, dtype=np.float64)   # noqa: E731
        _resolvent(f(H), f(Ct), f(Bt), s, out, False)
