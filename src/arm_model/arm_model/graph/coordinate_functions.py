"""Functions of one coordinate: the location of a moving via point (OpenSim's MovingPathPoint)
as sympy expressions of the coordinate's symbol, so that its velocity and moment arms follow
from the kinematics' exact derivatives.

``CoordinateFunction(function, coordinate, values)`` with ``function``:

``constant``        ``{value: V}``: V (no coordinate).
``linear``          ``{slope: A, intercept: B}``: A q + B (OpenSim's LinearFunction).
``piecewise_linear`` ``{x: [..], y: [..]}``: linear interpolation, extrapolated with the end
                    segments' slopes (OpenSim's PiecewiseLinearFunction).
``simm_spline``     ``{x: [..], y: [..]}``: the cubic spline of Forsythe, Malcolm and Moler
                    (1977, Computer Methods for Mathematical Computations, routine SPLINE):
                    end conditions match the third derivative of the cubic through the first
                    (last) four points; two points give the straight line, three a spline with
                    zero third-derivative ends. Outside [x_0, x_n] it is extended by the
                    tangent line at the end (OpenSim's SimmSpline uses the same spline and
                    extension).

Each is a ``sympy.Piecewise`` over the intervals (closed on the right), C2 inside the knots
for the spline; the switch of pieces is differentiated piecewise. ``clamp: [lo, hi]``
evaluates the function at the coordinate clamped to [lo, hi] (OpenSim's MovingPathPoint
clamps to the coordinate's range), constant outside it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from .expressions import symbol

FUNCTIONS = ("constant", "linear", "piecewise_linear", "simm_spline")


def fmm_spline_coefficients(x, y):
    """b, c, d of y_k + b_k t + c_k t^2 + d_k t^3 (t = q - x_k) on each interval: the
    Forsythe-Malcolm-Moler spline (module docstring). ``x`` strictly increasing."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    h = np.diff(x)
    if n == 2:
        slope = (y[1] - y[0]) / h[0]
        return np.full(2, slope), np.zeros(2), np.zeros(2)
    delta = np.diff(y) / h                         # first divided differences
    # tridiagonal system for sigma_k = s''(x_k) / 6 ... in the book's scaled form
    A = np.zeros((n, n))
    r = np.zeros(n)
    for i in range(1, n - 1):
        A[i, i - 1], A[i, i], A[i, i + 1] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        r[i] = delta[i] - delta[i - 1]
    A[0, 0], A[0, 1] = -h[0], h[0]
    A[n - 1, n - 2], A[n - 1, n - 1] = h[-1], -h[-1]
    if n > 3:
        # third divided differences of the first and last four points
        d3_first = ((delta[2] - delta[1]) / (x[3] - x[1]) - (delta[1] - delta[0]) / (x[2] - x[0]))
        d3_last = ((delta[-1] - delta[-2]) / (x[-1] - x[-3])
                   - (delta[-2] - delta[-3]) / (x[-2] - x[-4]))
        r[0] = h[0] ** 2 * d3_first / (x[3] - x[0])
        r[n - 1] = -h[-1] ** 2 * d3_last / (x[-1] - x[-4])
    sigma = np.linalg.solve(A, r)
    b = np.empty(n)
    c = 3.0 * sigma
    d = np.empty(n)
    b[:-1] = delta - h * (sigma[1:] + 2.0 * sigma[:-1])
    d[:-1] = (sigma[1:] - sigma[:-1]) / h
    b[-1] = delta[-1] + h[-1] * (sigma[-2] + 2.0 * sigma[-1])
    d[-1] = d[-2]
    return b, c, d


@dataclass(frozen=True)
class CoordinateFunction:
    """One coordinate of a moving point's location (module docstring)."""

    function: str
    coordinate: str | None
    values: tuple            # (value,), (slope, intercept) or (x tuple, y tuple)
    clamp: tuple | None = None

    @classmethod
    def from_dict(cls, d, where="function"):
        if not isinstance(d, dict):
            raise ValueError(f"{where} must be a mapping, not {d!r}")
        d = {k: v for k, v in d.items() if k != "__line__"}
        kind = d.get("function")
        if kind not in FUNCTIONS:
            raise ValueError(f"{where}: unknown function {kind!r} (known: "
                             f"{', '.join(FUNCTIONS)})")
        keys = {"constant": {"value"}, "linear": {"slope", "intercept"},
                "piecewise_linear": {"x", "y"}, "simm_spline": {"x", "y"}}[kind]
        allowed = keys | {"function"} | ({"coordinate", "clamp"} if kind != "constant"
                                         else set())
        if set(d) - allowed or not keys <= set(d):
            raise ValueError(f"{where}: {kind} takes {', '.join(sorted(allowed - {'function'}))}"
                             f", got {', '.join(sorted(map(str, set(d) - {'function'})))}")
        coordinate = d.get("coordinate")
        if kind != "constant" and (not isinstance(coordinate, str) or not coordinate):
            raise ValueError(f"{where}: {kind} needs the name of its coordinate")

        def number(v, what):
            try:
                value = (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                         else math.nan)
            except OverflowError:       # an integer too large for a float
                value = math.nan
            if not math.isfinite(value):
                raise ValueError(f"{where}: {what} must be a finite number, not {v!r}")
            return value

        if kind == "constant":
            return cls(kind, None, (number(d["value"], "value"),))
        clamp = d.get("clamp")
        if clamp is not None:
            if not isinstance(clamp, list) or len(clamp) != 2:
                raise ValueError(f"{where}: clamp must be [lower, upper], not {clamp!r}")
            clamp = (number(clamp[0], "clamp"), number(clamp[1], "clamp"))
            if not clamp[0] < clamp[1]:
                raise ValueError(f"{where}: clamp {list(clamp)} is not an interval")
        if kind == "linear":
            return cls(kind, coordinate, (number(d["slope"], "slope"),
                                          number(d["intercept"], "intercept")), clamp)
        xs, ys = d["x"], d["y"]
        if not isinstance(xs, list) or not isinstance(ys, list) or len(xs) != len(ys) \
                or len(xs) < 2:
            raise ValueError(f"{where}: x and y must be lists of the same length, at least 2")
        xs = tuple(number(v, "x") for v in xs)
        ys = tuple(number(v, "y") for v in ys)
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise ValueError(f"{where}: x must increase strictly, got {list(xs)}")
        return cls(kind, coordinate, (xs, ys), clamp)

    def to_dict(self):
        d = {"function": self.function}
        if self.coordinate is not None:
            d["coordinate"] = self.coordinate
        if self.function == "constant":
            d["value"] = self.values[0]
        elif self.function == "linear":
            d["slope"], d["intercept"] = self.values
        else:
            d["x"], d["y"] = list(self.values[0]), list(self.values[1])
        if self.clamp is not None:
            d["clamp"] = list(self.clamp)
        return d

    def expression(self):
        """The function as a sympy expression of the coordinate's symbol."""
        if self.function == "constant":
            return sp.Float(self.values[0])
        q = symbol(self.coordinate)
        if self.clamp is None:
            return self._of(q)
        lo, hi = (sp.Float(v) for v in self.clamp)
        return sp.Piecewise((self._of(lo), q < lo), (self._of(hi), q > hi), (self._of(q), True))

    def _of(self, q):
        """The function at ``q`` (a symbol or a number)."""
        if self.function == "linear":
            return sp.Float(self.values[0]) * q + sp.Float(self.values[1])
        if q.is_number:
            return sp.Float(float(sp.lambdify(symbol("_q"), self._of(symbol("_q")))(float(q))))
        xs, ys = (np.asarray(v) for v in self.values)
        if self.function == "piecewise_linear":
            slopes = np.diff(ys) / np.diff(xs)
            b = np.append(slopes, slopes[-1])
            c = d = np.zeros(len(xs))
        else:
            b, c, d = fmm_spline_coefficients(xs, ys)
        F = sp.Float
        pieces = [(F(ys[0]) + F(b[0]) * (q - F(xs[0])), q < F(xs[0]))]
        for k in range(len(xs) - 1):
            t = q - F(xs[k])
            pieces.append((F(ys[k]) + t * (F(b[k]) + t * (F(c[k]) + t * F(d[k]))),
                           q <= F(xs[k + 1])))
        pieces.append((F(ys[-1]) + F(b[-1]) * (q - F(xs[-1])), True))
        return sp.Piecewise(*pieces)
