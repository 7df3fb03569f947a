r"""Tensor-product cubic B-splines: a penalised fit on a grid, numpy and CasADi evaluation.

What :class:`~tescharge.surrogates.coil_limit.SmoothCoilLimit` is built from: clamped
cubic knot vectors with equal spans (:func:`uniform_knots`), the penalised least-squares
fit of gridded data (P-splines [1]_, :func:`pspline_grid_fit`), the numpy evaluation
(:func:`ndbspline`, scipy's ``NdBSpline``), the same spline as a CasADi SX expression
written with the Cox-de Boor recursion [2]_ (:func:`casadi_tensor_spline`), and its exact
re-expression on knots extended beyond the fitted range (:func:`extend_spline`, for
CasADi's native B-spline node).

The functions are unit-free: knots, grid axes and evaluation points are in the units of
each input axis, coefficients and values in the units of the fitted quantity.

References
----------
.. [1] Eilers, P. H. C. and Marx, B. D. (1996), "Flexible smoothing with
   B-splines and penalties", Statistical Science 11(2), 89-121.
.. [2] de Boor, C. (1978), A Practical Guide to Splines, Springer.
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError

__all__ = [
    "DEGREE",
    "uniform_knots",
    "pspline_grid_fit",
    "ndbspline",
    "casadi_tensor_spline",
    "cell_polynomials",
    "casadi_cell_spline",
    "extend_spline",
]

DEGREE = 3
"""Degree of every spline here (cubic: C² across simple interior knots) [-]."""


def uniform_knots(lo: float, hi: float, n_intervals: int) -> np.ndarray:
    """Clamped cubic knot vector with ``n_intervals`` equal spans on [lo, hi].

    Parameters
    ----------
    lo, hi : float
        Ends of the axis [units of the axis].
    n_intervals : int
        Number of equal knot spans.

    Returns
    -------
    ndarray
        ``n_intervals + 1 + 2 * DEGREE`` knots, the end knots repeated ``DEGREE + 1`` times.
    """
    inner = np.linspace(lo, hi, int(n_intervals) + 1)
    return np.concatenate([[lo] * DEGREE, inner, [hi] * DEGREE])


def pspline_grid_fit(axes, y, knots, lams):
    r"""Penalised least-squares tensor-product cubic B-spline of gridded data.

    Minimises :math:`\|(B_1 \otimes B_2 \otimes B_3) c - y\|^2 + \sum_d \lambda_d\,
    c^T (\ldots \otimes D_d^T D_d \otimes \ldots) c` where the other factors of the
    penalty term are the Gram matrices :math:`B_e^T B_e` (Eilers & Marx's second-difference
    penalty, weighted by the data along the other axes). Each axis' pair (Gram,
    penalty) is diagonalised by one generalised eigenproblem, so the whole system is
    diagonal in that basis and is solved exactly without forming it.

    Parameters
    ----------
    axes : sequence of array_like
        Grid nodes along each axis [units of the axis].
    y : array_like
        Data on the grid, shape ``tuple(len(a) for a in axes)`` [units of the fitted quantity].
    knots : sequence of ndarray
        Clamped cubic knot vector of each axis (:func:`uniform_knots`).
    lams : sequence of float
        Second-difference penalty weight of each axis [-].

    Returns
    -------
    ndarray
        Spline coefficients, one axis per input axis.
    """
    from scipy.interpolate import BSpline
    from scipy.linalg import eigh

    vs, mus, bs = [], [], []
    for x, t in zip(axes, knots):
        b = BSpline.design_matrix(np.asarray(x, float), t, DEGREE).toarray()
        m = b.shape[1]
        d = np.diff(np.eye(m), 2, axis=0)
        mu, v = eigh(d.T @ d, b.T @ b)
        vs.append(v)
        mus.append(np.maximum(mu, 0.0))
        bs.append(b)
    r = np.asarray(y, float)
    for ax, b in enumerate(bs):
        r = np.moveaxis(np.tensordot(b.T, np.moveaxis(r, ax, 0), axes=1), 0, ax)
    for ax, v in enumerate(vs):
        r = np.moveaxis(np.tensordot(v.T, np.moveaxis(r, ax, 0), axes=1), 0, ax)
    denom = np.ones(r.shape)
    for ax, (mu, lam) in enumerate(zip(mus, lams)):
        shape = [1] * r.ndim
        shape[ax] = -1
        denom = denom + float(lam) * mu.reshape(shape)
    c = r / denom
    for ax, v in enumerate(vs):
        c = np.moveaxis(np.tensordot(v, np.moveaxis(c, ax, 0), axes=1), 0, ax)
    return c


def ndbspline(knots, coefs):
    """The tensor-product spline as a scipy ``NdBSpline`` (numpy evaluation).

    Parameters
    ----------
    knots : sequence of array_like
        Knot vector of each axis.
    coefs : array_like
        Coefficients, one axis per input axis.

    Returns
    -------
    scipy.interpolate.NdBSpline
        Cubic, ``extrapolate=True``: outside the knot range it continues the end
        polynomial pieces.
    """
    from scipy.interpolate import NdBSpline

    return NdBSpline(tuple(np.asarray(t, float) for t in knots), np.asarray(coefs, float), DEGREE,
                     extrapolate=True)


def _casadi_basis(x, t):
    """Cubic B-spline basis of knot vector ``t`` at CasADi scalar ``x`` (Cox-de Boor).

    The first and last non-empty spans are extended to -inf/+inf, so outside the
    knot range the result continues the end polynomial pieces (as scipy's
    ``extrapolate=True``). Span indicators are comparisons, whose derivative is zero:
    derivatives are those of the active polynomial piece.
    """
    import casadi as ca

    t = [float(v) for v in t]
    n = len(t) - DEGREE - 1
    first, last = DEGREE, n - 1
    b = []
    for i in range(len(t) - 1):
        if t[i + 1] <= t[i]:
            b.append(0)
        elif i == first and i == last:
            b.append(1)
        elif i == first:
            b.append(x < t[i + 1])
        elif i == last:
            b.append(x >= t[i])
        else:
            b.append((x >= t[i]) * (x < t[i + 1]))
    for p in range(1, DEGREE + 1):
        nb = []
        for i in range(len(t) - 1 - p):
            term = 0
            d1 = t[i + p] - t[i]
            if d1 > 0 and not (isinstance(b[i], int) and b[i] == 0):
                term = term + (x - t[i]) / d1 * b[i]
            d2 = t[i + p + 1] - t[i + 1]
            if d2 > 0 and not (isinstance(b[i + 1], int) and b[i + 1] == 0):
                term = term + (t[i + p + 1] - x) / d2 * b[i + 1]
            nb.append(term)
        b = nb
    return ca.vertcat(*[bi if not isinstance(bi, int) else ca.SX(bi) for bi in b])


def casadi_tensor_spline(args, knots, coefs):
    """SX expression of a three-axis tensor-product spline at the SX scalars ``args``.

    Parameters
    ----------
    args : sequence of casadi.SX
        The three scalar inputs [units of each axis].
    knots : sequence of array_like
        Knot vector of each axis.
    coefs : array_like
        Coefficients, shape (n1, n2, n3).

    Returns
    -------
    casadi.SX
        The spline's value: the same as :func:`ndbspline` (to round-off), the end
        polynomial pieces continued outside the knot range.
    """
    import casadi as ca

    c = np.asarray(coefs, float)
    bases = [_casadi_basis(a, t) for a, t in zip(args, knots)]
    # contract the last axis first: value = sum_ijk c_ijk b1_i b2_j b3_k
    n1, n2, n3 = c.shape
    v = ca.mtimes(ca.DM(c.reshape(n1 * n2, n3)), bases[2])       # (n1 n2) x 1
    v = ca.reshape(v, n2, n1)                                       # column-major: v[j, i]
    v = ca.mtimes(v.T, bases[1])                                    # n1 x 1
    return ca.dot(v, bases[0])


def cell_polynomials(knots, coefs):
    r"""The tensor spline's polynomial piece on every cell of its knot grid, in local power form.

    On the cell :math:`[t^{(1)}_i, t^{(1)}_{i+1}] \times [t^{(2)}_j, t^{(2)}_{j+1}] \times [t^{(3)}_k,
    t^{(3)}_{k+1}]` the spline is :math:`\sum_{p,q,r=0}^{3} A_{ijkpqr}\, u^p v^q w^r` with the local
    coordinates :math:`u = (x_1 - t^{(1)}_i) / (t^{(1)}_{i+1} - t^{(1)}_i)` (and so on). Each axis' basis
    functions are converted once: the four active on a span, :math:`B_{\mu-3+a}`, have the power
    coefficients :math:`P_{a p} = B^{(p)}_{\mu-3+a}(t_\mu)\, h^p / p!`, and :math:`A` contracts the 64
    active coefficients with the three axes' :math:`P`.

    Parameters
    ----------
    knots : sequence of array_like
        Clamped cubic knot vector of each axis (simple interior knots, so that every span is a cell).
    coefs : array_like
        Coefficients, shape (n1, n2, n3).

    Returns
    -------
    (list of ndarray, ndarray)
        Each axis' cell boundaries (its distinct knots) and ``A`` of shape
        ``(c1, c2, c3, 4, 4, 4)``, ``c = n - 3`` cells per axis.
    """
    from math import factorial

    from scipy.interpolate import BSpline

    c = np.asarray(coefs, float)
    if c.ndim != 3:
        raise InputError(f"cell_polynomials: three axes expected, coefficients of shape {c.shape}")
    breaks, tables = [], []
    for t, n in zip(knots, c.shape):
        t = np.asarray(t, float)
        if len(t) != n + DEGREE + 1:
            raise InputError(f"cell_polynomials: {len(t)} knots for {n} coefficients (expected {n + DEGREE + 1})")
        b = t[DEGREE:n + 1]
        if np.any(np.diff(b) <= 0):
            raise InputError("cell_polynomials: interior knots must be simple and increasing")
        basis = BSpline(t, np.eye(n), DEGREE)
        h = np.diff(b)
        p = np.empty((n - DEGREE, DEGREE + 1, DEGREE + 1))   # [cell, a, power]
        for order in range(DEGREE + 1):
            d = basis.derivative(order)(b[:-1]) if order else basis(b[:-1])   # (cells, n)
            for a in range(DEGREE + 1):
                p[:, a, order] = d[np.arange(n - DEGREE), np.arange(n - DEGREE) + a] * h ** order / factorial(order)
        breaks.append(b)
        tables.append(p)
    window = np.lib.stride_tricks.sliding_window_view(c, (DEGREE + 1,) * 3)   # [i, j, k, a, b, c]
    a = np.einsum("iap,jbq,kcr,ijkabc->ijkpqr", *tables, window, optimize=True)
    return breaks, a


def casadi_cell_spline(args, knots, coefs):
    """MX expression of a three-axis tensor-product spline that evaluates only the active cell.

    The cell of each input is found by ``casadi.low`` on the axis' cell boundaries, its 64 power
    coefficients (:func:`cell_polynomials`) are read from a table (a piecewise-constant spline node with 64
    outputs, at the cell's midpoint), and a small SX function evaluates the polynomial by Horner's rule in
    the local coordinates. The value, gradient and Hessian therefore come from one lookup and straight-line
    code, where CasADi's B-spline node evaluates a separate derivative spline (with its own coefficients)
    for each first and second derivative. The coefficients read are constant within a cell, so they carry
    no derivative.

    Parameters
    ----------
    args : sequence of casadi.MX
        The three scalar inputs [units of each axis].
    knots : sequence of array_like
        Knot vector of each axis.
    coefs : array_like
        Coefficients, shape (n1, n2, n3).

    Returns
    -------
    casadi.MX
        The spline's value: the same as :func:`ndbspline` (to round-off), the end polynomial
        pieces continued outside the knot range.
    """
    import casadi as ca

    breaks, table = cell_polynomials(knots, coefs)
    n_cells = table.shape[:3]
    u = ca.SX.sym("u", 3)
    a = ca.SX.sym("a", (DEGREE + 1) ** 3)
    k = DEGREE + 1

    def horner(cs, x):
        r = cs[-1]
        for ci in reversed(cs[:-1]):
            r = r * x + ci
        return r

    in_w = [[horner([a[(p * k + q) * k + r] for r in range(k)], u[2]) for q in range(k)] for p in range(k)]
    in_v = [horner(in_w[p], u[1]) for p in range(k)]
    piece = ca.Function("cell_piece", [u, a], [horner(in_v, u[0])], ["u", "a"], ["value"],
                        {"is_diff_in": [True, False]})

    # the table as a piecewise-constant spline node with 64 outputs, read at the cell's midpoint: CasADi keeps a
    # node's coefficients inside it (an MX constant is copied at every interpreted evaluation)
    lookup = ca.Function.bspline("cell_coefficients", [[float(v) for v in b] for b in breaks],
                                 np.moveaxis(table.reshape(*n_cells, k ** 3), 3, 0).ravel(order="F").tolist(),
                                 [0, 0, 0], k ** 3, {})
    local, mid = [], []
    for x, b in zip(args, breaks):
        i = ca.low(ca.DM(b), x)                                   # the cell, clipped to the first and last
        lo = ca.MX(ca.DM(b[:-1]))[i]
        h = ca.MX(ca.DM(np.diff(b)))[i]
        local.append((x - lo) / h)
        mid.append(lo + 0.5 * h)
    return piece(ca.vertcat(*local), lookup(ca.vertcat(*mid)))


def extend_spline(knots, coefs, margin):
    """The same tensor spline on clamped knots extended by ``margin`` x range at both ends.

    Each original basis function, continued polynomially beyond its end knots, lies in
    the spline space of the extended knots (the old end knots become simple interior
    knots, where the continuation is C-infinity), so the conversion is exact: per axis,
    new = B_new(x)^-1 B_old(x) old at the Greville abscissae of the new knots.

    Parameters
    ----------
    knots : sequence of array_like
        Clamped cubic knot vector of each axis.
    coefs : array_like
        Coefficients, one axis per input axis.
    margin : float
        Extension at each end, as a fraction of each axis' range [-].

    Returns
    -------
    (list of ndarray, ndarray)
        The extended knot vectors and the coefficients on them.
    """
    from scipy.interpolate import BSpline

    new_knots, c = [], np.asarray(coefs, float)
    for ax, t in enumerate(knots):
        t = np.asarray(t, float)
        lo, hi = t[0], t[-1]
        w = margin * (hi - lo)
        inner = t[DEGREE:-DEGREE]
        tn = np.concatenate([[lo - w] * (DEGREE + 1), inner, [hi + w] * (DEGREE + 1)])
        n_old, n_new = len(t) - DEGREE - 1, len(tn) - DEGREE - 1
        x = np.clip([tn[i + 1:i + 1 + DEGREE].mean() for i in range(n_new)], tn[DEGREE], tn[-DEGREE - 1])
        b_new = BSpline.design_matrix(x, tn, DEGREE).toarray()
        b_old = np.column_stack([BSpline(t, np.eye(n_old)[i], DEGREE, extrapolate=True)(x)
                                 for i in range(n_old)])
        conv = np.linalg.solve(b_new, b_old)
        c = np.moveaxis(np.tensordot(conv, np.moveaxis(c, ax, 0), axes=1), 0, ax)
        new_knots.append(tn)
    return new_knots, c
