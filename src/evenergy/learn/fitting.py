"""Curve fits of the article's eq. 16 and 17 and of its linear regeneration map.

The article (Mediouni et al., Energies 2022, section 5.2.2 and 5.3) fits

* eq. 16, ``P_electric = k1 exp(k2 P_mech) + k3 exp(k4 P_mech)`` (deceleration with braking),
* ``P_electric = k5 P_mech + k6`` (deceleration without braking), and
* eq. 17, ``eta = k7 exp(k8 a) + k9 exp(k10 a)`` (regeneration efficiency against deceleration),

with MATLAB's ``fit`` (models ``exp2`` and ``poly1``): nonlinear least squares by a trust-region
algorithm, at most 600 iterations, a function tolerance of 1e-6, and coefficients reported with
95 % confidence bounds, R-square and RMSE (Tables 7 and 8). This module does the same with
:func:`scipy.optimize.least_squares` (``method='trf'``):

* models ``exp1`` (``a*exp(b*x)``), ``exp2`` (``a*exp(b*x) + c*exp(d*x)``), ``poly1``
  (``p1*x + p2``, solved exactly by linear least squares) and any user function ``f(x, *params)``;
* automatic starting points (no guess from the user): ``x`` is centred and scaled to [-1, 1] and
  ``y`` scaled to unit magnitude inside the fit, several starts are tried (a grid of rate pairs with
  the amplitudes solved linearly, exp1 fits on the two halves of the data, a log-linear fit) and the
  one with the smallest SSE is kept; coefficients are reported in the original units;
* ``exp2`` terms are ordered so that ``b >= d``;
* 95 % bounds as MATLAB's ``confint``: ``value +- t(0.975, n - p) * sqrt(diag(C))`` with
  ``C = inv(J^T J) * SSE / (n - p)`` and ``J`` the Jacobian of the (weighted) residuals at the solution.

Statistics follow MATLAB's goodness-of-fit structure: ``sse``, ``rsquare`` (here ``r2``),
``adjrsquare`` (``adj_r2``), ``rmse = sqrt(SSE / dof)``, ``dfe`` (``dof``).
"""

from __future__ import annotations

import inspect
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from evenergy._util.io import read_text_bounded
from evenergy.errors import FitError, ModelFileError

FORMAT_NAME = "evenergy.curve_fit"
FORMAT_VERSION = "1.0"
#: The article's solver settings (section 5.2.2): at most 600 iterations, function tolerance 1e-6.
MAX_ITERATIONS = 600
FTOL = 1e-6
CONFIDENCE_LEVEL = 0.95

__all__ = [
    "CurveModel",
    "FitResult",
    "MODELS",
    "fit_curve",
    "load_xy",
    "plot_fit",
    "FORMAT_NAME",
    "FORMAT_VERSION",
]


# ----------------------------------------------------------------------------------------------
# models


def _exp1(x, a, b):
    return a * np.exp(b * x)


def _exp1_jac(x, a, b):
    e = np.exp(b * x)
    return np.column_stack([e, a * x * e])


def _exp2(x, a, b, c, d):
    return a * np.exp(b * x) + c * np.exp(d * x)


def _exp2_jac(x, a, b, c, d):
    e1 = np.exp(b * x)
    e2 = np.exp(d * x)
    return np.column_stack([e1, a * x * e1, e2, c * x * e2])


def _poly1(x, p1, p2):
    return p1 * x + p2


def _poly1_jac(x, p1, p2):
    return np.column_stack([x, np.ones_like(x)])


@dataclass(frozen=True)
class CurveModel:
    """A model ``y = func(x, *params)``: its name, coefficient names, expression and derivative.

    ``jac(x, *params)`` returns the ``(n, p)`` matrix of partial derivatives; when it is ``None``
    the fit uses finite differences.
    """

    name: str
    names: tuple[str, ...]
    expression: str
    func: Callable
    jac: Callable | None = None

    @property
    def n_params(self) -> int:
        return len(self.names)


MODELS: dict[str, CurveModel] = {
    "exp1": CurveModel("exp1", ("a", "b"), "a*exp(b*x)", _exp1, _exp1_jac),
    "exp2": CurveModel("exp2", ("a", "b", "c", "d"), "a*exp(b*x) + c*exp(d*x)", _exp2, _exp2_jac),
    "poly1": CurveModel("poly1", ("p1", "p2"), "p1*x + p2", _poly1, _poly1_jac),
}


def _resolve_model(model, names) -> CurveModel:
    if isinstance(model, CurveModel):
        base = model
    elif isinstance(model, str):
        key = model.strip().lower()
        if key not in MODELS:
            raise FitError(f"model '{model}': expected one of {', '.join(MODELS)} or a callable f(x, *params)")
        base = MODELS[key]
    elif callable(model):
        if names is None:
            try:
                params = list(inspect.signature(model).parameters.values())
            except (TypeError, ValueError):
                params = []
            if len(params) < 2 or any(p.kind not in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) for p in params):
                raise FitError(
                    f"model {getattr(model, '__name__', model)!r}: cannot read parameter names from its "
                    "signature; pass names=[...]"
                )
            names = [p.name for p in params[1:]]
        label = getattr(model, "__name__", "custom")
        base = CurveModel(label if label != "<lambda>" else "custom", tuple(names), "custom", model, None)
        return base
    else:
        raise FitError(f"model {model!r}: expected a model name ({', '.join(MODELS)}) or a callable")
    if names is not None:
        names = tuple(str(n) for n in names)
        if len(names) != base.n_params:
            raise FitError(
                f"names {list(names)}: model '{base.name}' has {base.n_params} coefficients "
                f"({', '.join(base.names)}), got {len(names)} names"
            )
        base = CurveModel(base.name, names, base.expression, base.func, base.jac)
    if len(set(base.names)) != len(base.names):
        raise FitError(f"names {list(base.names)}: coefficient names must be distinct")
    return base


# ----------------------------------------------------------------------------------------------
# result


def _fmt4(v: float) -> str:
    """MATLAB's display of fit coefficients: four significant digits (``%.4g``)."""
    if v is None or not np.isfinite(v):
        return "NaN" if (v is None or np.isnan(v)) else ("Inf" if v > 0 else "-Inf")
    return f"{v:.4g}"


@dataclass
class FitResult:
    """A fitted curve: coefficients with 95 % bounds and goodness of fit (MATLAB's ``cfit`` + ``gof``)."""

    model: str
    names: tuple[str, ...]
    values: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    covariance: np.ndarray
    sse: float
    r2: float
    adj_r2: float
    rmse: float
    dof: int
    n: int
    converged: bool
    message: str
    iterations: int
    expression: str = ""
    level: float = CONFIDENCE_LEVEL
    _func: Callable | None = field(default=None, repr=False, compare=False)
    _jac: Callable | None = field(default=None, repr=False, compare=False)

    # ---- access

    @property
    def coefficients(self) -> dict[str, float]:
        return {k: float(v) for k, v in zip(self.names, self.values)}

    def __getitem__(self, name: str) -> float:
        try:
            return float(self.values[self.names.index(name)])
        except ValueError:
            raise KeyError(f"coefficient '{name}': this {self.model} fit has {', '.join(self.names)}") from None

    def _function(self) -> Callable:
        if self._func is None:
            raise FitError(
                f"model '{self.model}' is a user function that is not stored with the fit; "
                "load it with FitResult.from_json(path, func=f)"
            )
        return self._func

    # ---- prediction

    def predict(self, x) -> np.ndarray:
        """Values of the fitted curve at ``x`` (same units as the data fitted)."""
        x = np.asarray(x, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(self._function()(x, *self.values), dtype=float)

    def _gradient(self, x: np.ndarray) -> np.ndarray:
        if self._jac is not None:
            with np.errstate(over="ignore", invalid="ignore"):
                return np.asarray(self._jac(x, *self.values), dtype=float).reshape(x.size, -1)
        return _numeric_jacobian(self._function(), x, self.values)

    def confint(self, level: float = CONFIDENCE_LEVEL) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper confidence bounds of the coefficients at ``level`` (MATLAB's ``confint``)."""
        half = _t_quantile(level, self.dof) * np.sqrt(np.diag(self.covariance))
        return self.values - half, self.values + half

    def predict_interval(self, x, level: float = CONFIDENCE_LEVEL, kind: str = "observation"):
        """Non-simultaneous bounds at ``x`` (MATLAB's ``predint``).

        ``kind='functional'`` bounds the fitted curve itself, ``'observation'`` a new observation
        (adds the residual variance ``rmse**2``). Returns ``(lower, upper)`` arrays.
        """
        x = np.atleast_1d(np.asarray(x, dtype=float)).ravel()
        g = self._gradient(x)
        var = np.einsum("ij,jk,ik->i", g, self.covariance, g)
        if kind == "observation":
            var = var + self.rmse**2
        elif kind != "functional":
            raise FitError(f"kind '{kind}': expected 'observation' or 'functional'")
        half = _t_quantile(level, self.dof) * np.sqrt(np.maximum(var, 0.0))
        yhat = self.predict(x)
        return yhat - half, yhat + half

    # ---- display

    def table(self) -> str:
        """The fit in the layout of the article's Tables 7 and 8."""
        pct = int(round(self.level * 100))
        lines = [
            f"General model {self.model}:",
            f"  f(x) = {self.expression}" if self.expression else "",
            f"Coefficients (with {pct}% confidence bounds):",
        ]
        lines = [s for s in lines if s]
        for name, v, lo, hi in zip(self.names, self.values, self.lower, self.upper):
            lines.append(f"  {name} = {_fmt4(v)} ({_fmt4(lo)}, {_fmt4(hi)})")
        lines.append(f"R-square: {_fmt4(self.r2)}")
        lines.append(f"Adjusted R-square: {_fmt4(self.adj_r2)}")
        lines.append(f"RMSE: {_fmt4(self.rmse)}")
        lines.append(f"SSE: {_fmt4(self.sse)}  (n = {self.n}, dof = {self.dof})")
        if not self.converged:
            lines.append(f"WARNING: the fit did not converge: {self.message}")
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()

    # ---- persistence

    def to_dict(self) -> dict:
        """A JSON-ready dictionary (non-finite numbers become ``None``)."""
        coefficients = {
            name: {"value": _num(v), "lower": _num(lo), "upper": _num(hi)}
            for name, v, lo, hi in zip(self.names, self.values, self.lower, self.upper)
        }
        return {
            "format": FORMAT_NAME,
            "format_version": FORMAT_VERSION,
            "model": self.model,
            "expression": self.expression,
            "coefficient_names": list(self.names),
            "coefficients": coefficients,
            "level": self.level,
            "covariance": [[_num(c) for c in row] for row in np.asarray(self.covariance)],
            "r2": _num(self.r2),
            "adj_r2": _num(self.adj_r2),
            "rmse": _num(self.rmse),
            "sse": _num(self.sse),
            "n": int(self.n),
            "dof": int(self.dof),
            "converged": bool(self.converged),
            "message": self.message,
            "iterations": int(self.iterations),
        }

    def to_json(self, path) -> Path:
        """Write the fit to ``path`` (atomically: a temporary file renamed into place)."""
        from evenergy._util.io import atomic_write_text

        text = json.dumps(self.to_dict(), indent=2, allow_nan=False)
        return atomic_write_text(path, text + "\n", make_parent=True)

    @classmethod
    def from_dict(cls, d: dict, func: Callable | None = None, source: str = "input") -> FitResult:
        """Rebuild a fit from :meth:`to_dict`; ``func`` is needed only for a user model."""
        if not isinstance(d, dict):
            raise ModelFileError(f"{source}: expected a JSON object, found {type(d).__name__}")
        if d.get("format") != FORMAT_NAME:
            raise ModelFileError(f"{source}, key 'format': expected '{FORMAT_NAME}', found {d.get('format')!r}")
        version = str(d.get("format_version", ""))
        major = version.split(".")[0]
        if major != FORMAT_VERSION.split(".")[0]:
            raise ModelFileError(
                f"{source}, key 'format_version': expected {FORMAT_VERSION.split('.')[0]}.x, found {version!r}"
            )
        required = [
            "model",
            "coefficient_names",
            "coefficients",
            "covariance",
            "r2",
            "adj_r2",
            "rmse",
            "sse",
            "n",
            "dof",
            "converged",
        ]
        for key in required:
            if key not in d:
                raise ModelFileError(f"{source}, key '{key}': missing")
        names = tuple(str(n) for n in d["coefficient_names"])
        coeffs = d["coefficients"]
        try:
            values = np.array([_unnum(coeffs[n]["value"]) for n in names])
            lower = np.array([_unnum(coeffs[n]["lower"]) for n in names])
            upper = np.array([_unnum(coeffs[n]["upper"]) for n in names])
            cov = np.array([[_unnum(c) for c in row] for row in d["covariance"]], dtype=float)
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"{source}, key 'coefficients': malformed entry ({exc!r})") from None
        p = len(names)
        if cov.shape != (p, p):
            raise ModelFileError(f"{source}, key 'covariance': expected a {p}x{p} matrix, found shape {cov.shape}")
        model = str(d["model"])
        jac = None
        if model in MODELS and func is None:
            if len(names) != MODELS[model].n_params:
                raise ModelFileError(
                    f"{source}, key 'coefficient_names': model '{model}' has {MODELS[model].n_params} "
                    f"coefficients, found {len(names)}"
                )
            func, jac = MODELS[model].func, MODELS[model].jac
        return cls(
            model=model,
            names=names,
            values=values,
            lower=lower,
            upper=upper,
            covariance=cov,
            sse=_unnum(d["sse"]),
            r2=_unnum(d["r2"]),
            adj_r2=_unnum(d["adj_r2"]),
            rmse=_unnum(d["rmse"]),
            dof=int(d["dof"]),
            n=int(d["n"]),
            converged=bool(d["converged"]),
            message=str(d.get("message", "")),
            iterations=int(d.get("iterations", 0)),
            expression=str(d.get("expression", "")),
            level=float(d.get("level", CONFIDENCE_LEVEL)),
            _func=func,
            _jac=jac,
        )

    @classmethod
    def from_json(cls, path, func: Callable | None = None) -> FitResult:
        """Load a fit written by :meth:`to_json`; a different major format version raises ModelFileError."""
        path = Path(path)
        try:
            d = json.loads(read_text_bounded(path, what="fit file"))
        except FileNotFoundError:
            raise ModelFileError(f"{path}: file not found") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ModelFileError(f"{path}: not a readable JSON fit file ({exc})") from None
        return cls.from_dict(d, func=func, source=str(path))


def _num(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _unnum(v):
    return float("nan") if v is None else float(v)


def _t_quantile(level: float, dof: int) -> float:
    from scipy import stats

    if not 0.0 < level < 1.0:
        raise FitError(f"level {level}: expected a confidence level between 0 and 1")
    return float(stats.t.ppf(0.5 + level / 2.0, dof))


# ----------------------------------------------------------------------------------------------
# input checks


def _as_vector(v, label: str) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError) as exc:
        raise FitError(f"{label}: expected numbers, found values that do not convert ({exc})") from None
    if a.ndim > 1 and max(a.shape) == a.size:  # a column or row vector
        a = a.ravel()
    if a.ndim != 1:
        raise FitError(f"{label}: expected a one-dimensional array, found shape {a.shape}")
    return a


def _positions(mask: np.ndarray, limit: int = 5) -> str:
    idx = np.flatnonzero(mask)
    shown = ", ".join(str(i) for i in idx[:limit])
    return shown + (f", ... ({idx.size - limit} more)" if idx.size > limit else "")


def _check_data(x, y, weights, p: int):
    x = _as_vector(x, "x")
    y = _as_vector(y, "y")
    if x.size != y.size:
        raise FitError(f"x and y: expected the same length, found {x.size} x values and {y.size} y values")
    for arr, label in ((x, "x"), (y, "y")):
        bad = ~np.isfinite(arr)
        if bad.any():
            raise FitError(
                f"{label}: expected finite numbers, found {int(bad.sum())} non-finite (NaN or inf) of {arr.size} "
                f"at index {_positions(bad)}"
            )
    w = None
    if weights is not None:
        w = _as_vector(weights, "weights")
        if w.size != x.size:
            raise FitError(f"weights: expected {x.size} values (one per point), found {w.size}")
        bad = ~np.isfinite(w) | (w < 0)
        if bad.any():
            raise FitError(
                f"weights: expected finite values >= 0, found {int(bad.sum())} others at index {_positions(bad)}"
            )
    n_eff = int(np.count_nonzero(w > 0)) if w is not None else x.size
    if n_eff <= p:
        raise FitError(
            f"data: a model of {p} coefficients needs more than {p} points (with non-zero weight), found {n_eff}"
        )
    xs = x if w is None else x[w > 0]
    if np.ptp(xs) == 0.0:
        raise FitError(f"x: expected at least two distinct values, found all {xs.size} points at x = {xs[0]:g}")
    if np.unique(xs).size < p:
        raise FitError(
            f"x: a model of {p} coefficients needs at least {p} distinct x values, found {np.unique(xs).size}"
        )
    return x, y, w


def _check_bounds(bounds, names) -> tuple[np.ndarray, np.ndarray] | None:
    if bounds is None:
        return None
    p = len(names)
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise FitError("bounds: expected a pair (lower, upper) of sequences, one value per coefficient") from None
    lo = np.broadcast_to(np.asarray(lo, dtype=float), (p,)).copy()
    hi = np.broadcast_to(np.asarray(hi, dtype=float), (p,)).copy()
    bad = ~(lo < hi)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise FitError(f"bounds, coefficient '{names[i]}': expected lower < upper, found {lo[i]:g} >= {hi[i]:g}")
    return lo, hi


# ----------------------------------------------------------------------------------------------
# linear algebra helpers


#: Condition number of the column-scaled Jacobian above which the fit is reported as ill-posed
#: (well-posed fits of Tables 7-8 have 10-40; 1e6 inflates the coefficient variances by ~1e12).
_ILL_CONDITIONED = 1e6


def _covariance(J: np.ndarray, sse: float, dof: int) -> tuple[np.ndarray, float]:
    """``inv(J^T J) * SSE / dof`` through an SVD of the column-scaled Jacobian.

    Returns the covariance and the condition number of the scaled Jacobian (``inf`` when it is
    rank deficient; the covariance is then NaN).
    """
    norms = np.linalg.norm(J, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    Js = J / norms
    _, s, vt = np.linalg.svd(Js, full_matrices=False)
    tol = np.finfo(float).eps * max(J.shape) * (s[0] if s.size else 0.0)
    if not (s.size == J.shape[1] and s[-1] > tol):
        return np.full((J.shape[1], J.shape[1]), np.nan), float("inf")
    cov_s = (vt.T / s**2) @ vt
    cov = cov_s / np.outer(norms, norms) * (sse / dof)
    return cov, float(s[0] / s[-1])


def _numeric_jacobian(func, x, params) -> np.ndarray:
    """Central-difference Jacobian of ``func(x, *params)`` with respect to the parameters."""
    params = np.asarray(params, dtype=float)
    cols = []
    for j in range(params.size):
        h = np.cbrt(np.finfo(float).eps) * max(abs(params[j]), 1e-8 if params[j] == 0 else abs(params[j]))
        if params[j] == 0:
            h = np.cbrt(np.finfo(float).eps)
        up = params.copy()
        dn = params.copy()
        up[j] += h
        dn[j] -= h
        with np.errstate(over="ignore", invalid="ignore"):
            cols.append((np.asarray(func(x, *up), float) - np.asarray(func(x, *dn), float)) / (up[j] - dn[j]))
    return np.column_stack(cols)


def _wlstsq(A: np.ndarray, v: np.ndarray, sw: np.ndarray) -> np.ndarray:
    return np.linalg.lstsq(A * sw[:, None], v * sw, rcond=None)[0]


# ----------------------------------------------------------------------------------------------
# starting points (in scaled units: u in [-1, 1], v = y / sy)

#: Rates (in units of 1 / half-range of x) tried as a grid for exp1 and exp2 starts.
_RATE_GRID = np.array([-10.0, -6.0, -3.5, -2.0, -1.0, -0.5, -0.2, -0.05, 0.0, 0.05, 0.2, 0.5, 1.0, 2.0, 3.5, 6.0, 10.0])


def _exp1_linear_start(u, v, w):
    """exp1 start by a weighted log-linear fit, or by a rate grid when v changes sign."""
    if np.all(v > 0) or np.all(v < 0):
        sign = np.sign(v[0])
        # weights v**2 undo the log transform's emphasis on small values
        lw = np.sqrt(w) * np.abs(v)
        coef = np.linalg.lstsq(np.column_stack([np.ones_like(u), u]) * lw[:, None], np.log(np.abs(v)) * lw, rcond=None)[
            0
        ]
        A, B = sign * np.exp(coef[0]), coef[1]
        if np.isfinite(A) and np.isfinite(B) and abs(B) < 50:
            return np.array([A, B])
    # grid of rates, amplitude solved linearly
    best, best_sse = None, np.inf
    for r in _RATE_GRID:
        e = np.exp(r * u)
        A = np.sum(w * e * v) / np.sum(w * e * e)
        sse = np.sum(w * (v - A * e) ** 2)
        if sse < best_sse:
            best, best_sse = np.array([A, r]), sse
    return best


def _amplitudes(u, v, w, B, D):
    """Best amplitudes (A, C) for fixed rates (B, D), or None when the two terms are collinear."""
    E = np.column_stack([np.exp(B * u), np.exp(D * u)])
    sw = np.sqrt(w)
    Es = E * sw[:, None]
    if np.linalg.cond(Es) > 1e10:
        return None
    A, C = np.linalg.lstsq(Es, v * sw, rcond=None)[0]
    return np.array([A, B, C, D])


def _exp2_starts(u, v, w, n_grid: int = 3) -> list[np.ndarray]:
    starts: list[np.ndarray] = []
    # 1. grid of rate pairs, amplitudes by linear least squares (all pairs at once)
    R = _RATE_GRID
    E = np.exp(np.outer(u, R))  # (n, k)
    G = (E * w[:, None]).T @ E  # Gram matrix
    g = (E * w[:, None]).T @ v
    vv = float(np.sum(w * v * v))
    i, j = np.triu_indices(R.size, k=1)
    gii, gjj, gij = G[i, i], G[j, j], G[i, j]
    det = gii * gjj - gij**2
    ok = det > 1e-10 * gii * gjj
    with np.errstate(divide="ignore", invalid="ignore"):
        A = (gjj * g[i] - gij * g[j]) / det
        C = (gii * g[j] - gij * g[i]) / det
        sse = vv - (A * g[i] + C * g[j])
    sse = np.where(ok & np.isfinite(sse), sse, np.inf)
    for k in np.argsort(sse)[:n_grid]:
        if np.isfinite(sse[k]):
            # order the larger rate first (i < j means R[i] < R[j])
            starts.append(np.array([C[k], R[j[k]], A[k], R[i[k]]]))
    # 2. exp1 fits on the two halves of the data, amplitudes refitted on all of it
    med = np.median(u)
    lo, hi = u <= med, u > med
    if lo.sum() >= 2 and hi.sum() >= 2 and np.ptp(u[lo]) > 0 and np.ptp(u[hi]) > 0:
        s1 = _exp1_linear_start(u[hi], v[hi], w[hi])
        s2 = _exp1_linear_start(u[lo], v[lo], w[lo])
        B, D = s1[1], s2[1]
        if abs(B - D) < 1e-3:
            B, D = B + 0.5, D - 0.5
        s = _amplitudes(u, v, w, max(B, D), min(B, D))
        if s is not None:
            starts.append(s)
    # 3. one log-linear exp1 term plus a constant-like second term
    s1 = _exp1_linear_start(u, v, w)
    B = s1[1]
    D = 0.0 if abs(B) > 0.1 else B - 1.0
    s = _amplitudes(u, v, w, max(B, D), min(B, D))
    if s is not None:
        starts.append(s)
    return starts


# ----------------------------------------------------------------------------------------------
# solvers


def _solve_trf(fun, jac, p0, lb, ub, x_scale, ftol=FTOL, tol=1e-10, max_nfev=MAX_ITERATIONS):
    """One run of scipy's trust-region reflective solver (MATLAB's 'trust-region' of ``fit``).

    With an analytic Jacobian (or with finite differences, which 'trf' does not count) one
    function evaluation is one iteration, so ``max_nfev`` caps the iterations.
    """
    from scipy.optimize import least_squares

    p0 = np.clip(np.asarray(p0, dtype=float), lb, ub)
    # least_squares wants a strictly feasible start
    inside = np.isfinite(lb) | np.isfinite(ub)
    if inside.any():
        span = np.where(np.isfinite(ub - lb), ub - lb, np.maximum(np.abs(p0), 1.0))
        p0 = np.where(p0 <= lb, lb + 1e-10 * span, p0)
        p0 = np.where(p0 >= ub, ub - 1e-10 * span, p0)
    with np.errstate(over="ignore", invalid="ignore"):
        return least_squares(
            fun,
            p0,
            jac=jac if jac is not None else "2-point",
            bounds=(lb, ub),
            method="trf",
            ftol=ftol,
            xtol=tol,
            gtol=tol,
            max_nfev=max_nfev,
            x_scale=x_scale,
        )


def _search_then_polish(fun, jac, starts, lb, ub, x_scale, max_iterations=MAX_ITERATIONS):
    """Run the article's solver from each start, keep the best, then refine it to the optimum.

    The search uses the article's settings (trust region, function tolerance 1e-6, at most 600
    iterations). The best run is then continued with tight tolerances within what remains of the
    600-iteration budget, so that the reported coefficients are the least-squares optimum (to about
    1e-10 relative) and do not depend on which start reached it first.
    """
    # try the most promising starts first; stop once two runs agree on the smallest SSE
    starts = [np.clip(np.asarray(s, dtype=float), lb, ub) for s in starts]
    initial = []
    for s in starts:
        with np.errstate(over="ignore", invalid="ignore"):
            r0 = fun(s)
        initial.append(float(r0 @ r0) if np.all(np.isfinite(r0)) else np.inf)
    order = [i for i in np.argsort(initial, kind="stable") if np.isfinite(initial[i])]
    best = None
    converged_costs: list[float] = []
    for i in order:
        res = _solve_trf(fun, jac, starts[i], lb, ub, x_scale, max_nfev=max_iterations)
        # prefer converged runs, then the smallest SSE
        if best is None or (res.status <= 0, res.cost) < (best.status <= 0, best.cost):
            best = res
        if res.status > 0:
            converged_costs.append(float(res.cost))
            agree = [c for c in converged_costs if c <= best.cost * (1.0 + 1e-7) + 1e-300]
            if best.status > 0 and len(agree) >= 2:
                break
    if best is None:
        return None, False, "no finite starting point", 0
    iterations = int(best.njev or best.nfev)
    converged = bool(best.status > 0)
    message = _status_message(best, max_iterations)
    remaining = max_iterations - int(best.nfev)
    x = best.x
    if converged and remaining > 0:
        pol = _solve_trf(fun, jac, best.x, lb, ub, x_scale, ftol=1e-13, tol=1e-13, max_nfev=remaining)
        if pol.cost <= best.cost:
            x = pol.x
            iterations += int(pol.njev or pol.nfev)
    return x, converged, message, iterations


def _status_message(res, max_iterations: int) -> str:
    return {
        -1: "improper input parameters",
        0: f"stopped before converging: the maximum number of iterations ({max_iterations}) was reached",
        1: "converged: gradient norm below tolerance",
        2: f"converged: relative change of SSE below {FTOL:g}",
        3: "converged: relative change of the coefficients below tolerance",
        4: "converged: relative change of SSE and coefficients below tolerance",
    }.get(res.status, str(res.message))


def _fit_exp(model: CurveModel, x, y, w, p0, bounds, max_iterations):
    """exp1 / exp2 in scaled units, then back to the original units."""
    p = model.n_params
    n_terms = p // 2
    xc = 0.5 * (x.min() + x.max()) if bounds is None else 0.0
    sx = 0.5 * np.ptp(x) if bounds is None else float(np.max(np.abs(x)))
    sy = float(np.max(np.abs(y)))
    if sy == 0.0:
        sy = 1.0
    u = (x - xc) / sx
    v = y / sy
    sw = np.sqrt(w)

    def to_scaled(q):
        q = np.asarray(q, dtype=float).copy()
        for t in range(n_terms):
            a, b = q[2 * t], q[2 * t + 1]
            q[2 * t], q[2 * t + 1] = a * np.exp(b * xc) / sy, b * sx
        return q

    def from_scaled(q):
        q = np.asarray(q, dtype=float).copy()
        for t in range(n_terms):
            A, B = q[2 * t], q[2 * t + 1]
            b = B / sx
            with np.errstate(over="ignore"):
                q[2 * t], q[2 * t + 1] = sy * A * np.exp(-b * xc), b
        return q

    def fun(q):
        return (model.func(u, *q) - v) * sw

    def jac(q):
        return model.jac(u, *q) * sw[:, None]

    if bounds is None:
        lb, ub = np.full(p, -np.inf), np.full(p, np.inf)
    else:
        # xc = 0: the map to scaled units is linear, a -> a / sy, b -> b * sx
        scale = np.tile([1.0 / sy, sx], n_terms)
        lb, ub = bounds[0] * scale, bounds[1] * scale

    if p0 is not None:
        starts = [to_scaled(p0)]
    elif n_terms == 1:
        starts = [_exp1_linear_start(u, v, w)]
    else:
        starts = _exp2_starts(u, v, w)
    q, converged, message, iterations = _search_then_polish(fun, jac, starts, lb, ub, 1.0, max_iterations)
    if q is None:
        raise FitError(f"model '{model.name}': no finite starting point could be built from the data")
    q = q.copy()
    if n_terms == 2 and q[1] < q[3]:
        q = q[[2, 3, 0, 1]]
    params = from_scaled(q)
    if not np.all(np.isfinite(params)):
        raise FitError(
            f"model '{model.name}': the coefficients overflow in the original units of x "
            f"(scaled solution {q.tolist()}); shift x closer to zero"
        )
    return params, converged, message, iterations


def _fit_poly1(x, y, w, bounds):
    xc = 0.5 * (x.min() + x.max()) if bounds is None else 0.0
    sx = 0.5 * np.ptp(x) if bounds is None else float(np.max(np.abs(x)))
    sy = float(np.max(np.abs(y))) or 1.0
    u = (x - xc) / sx
    v = y / sy
    sw = np.sqrt(w)
    A = np.column_stack([u, np.ones_like(u)])
    if bounds is None:
        P1, P2 = _wlstsq(A, v, sw)
        msg = "exact linear least-squares solution"
    else:
        from scipy.optimize import lsq_linear

        scale = np.array([sx / sy, 1.0 / sy])
        res = lsq_linear(A * sw[:, None], v * sw, bounds=(bounds[0] * scale, bounds[1] * scale), method="bvls")
        P1, P2 = res.x
        msg = "bounded linear least-squares solution"
    p1 = sy * P1 / sx
    p2 = sy * (P2 - P1 * xc / sx)
    return np.array([p1, p2]), True, msg, 1


def _fit_generic(model: CurveModel, x, y, w, p0, bounds, max_iterations):
    p = model.n_params
    q0 = np.ones(p) if p0 is None else np.asarray(p0, dtype=float)
    sw = np.sqrt(w)

    def fun(q):
        return (np.asarray(model.func(x, *q), dtype=float) - y) * sw

    jac = None
    if model.jac is not None:

        def jac(q):  # noqa: E306
            return np.asarray(model.jac(x, *q), dtype=float) * sw[:, None]

    lb, ub = (np.full(p, -np.inf), np.full(p, np.inf)) if bounds is None else bounds
    with np.errstate(over="ignore", invalid="ignore"):
        r0 = fun(np.clip(q0, lb, ub))
    if r0.shape != y.shape:
        raise FitError(f"model '{model.name}': f(x, *params) returned shape {r0.shape}, expected {y.shape}")
    if not np.all(np.isfinite(r0)):
        raise FitError(
            f"model '{model.name}': f(x, *p0) is not finite at the starting point p0 = {np.clip(q0, lb, ub).tolist()}; "
            "pass another p0"
        )
    q, converged, message, iterations = _search_then_polish(fun, jac, [q0], lb, ub, "jac", max_iterations)
    return q, converged, message, iterations


# ----------------------------------------------------------------------------------------------
# public API


def fit_curve(
    x,
    y,
    model="exp2",
    names: Sequence[str] | None = None,
    p0: Sequence[float] | None = None,
    bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    weights=None,
    *,
    max_iterations: int = MAX_ITERATIONS,
) -> FitResult:
    """Fit ``y = f(x)`` by (weighted) least squares, as MATLAB's ``fit`` does.

    Parameters
    ----------
    x, y : array_like
        Same length, finite, in any units; the coefficients come in the units these imply (the
        article fits battery power [W] against mechanical power [W]).
    model : str, CurveModel or callable
        ``'exp2'`` (``a*exp(b*x) + c*exp(d*x)``, eq. 16-17 of the article), ``'exp1'``
        (``a*exp(b*x)``), ``'poly1'`` (``p1*x + p2``), a :class:`CurveModel`, or a callable
        ``f(x, *params)`` (its parameter names come from its signature unless ``names`` is given).
    names : sequence of str, optional
        Coefficient names to report (e.g. ``['k1', 'k2', 'k3', 'k4']``); default MATLAB's.
    p0 : sequence of float, optional
        Starting values in the original units. Not needed for the built-in models (they compute
        robust starts); for a callable the default is all ones.
    bounds : (sequence of float, sequence of float), optional
        ``(lower, upper)``, one value (or a scalar) per coefficient, ``-inf``/``inf`` for none.
    weights : array_like, optional
        Non-negative weights ``w_i`` of the squared residuals [-] (MATLAB's ``Weights``).
    max_iterations : int
        Cap on the solver's iterations per start [-] (the article's 600).

    Returns
    -------
    FitResult
        Coefficients ``values`` with 95 % bounds ``lower``, ``upper`` (in the units of x and y),
        ``r2``, ``adj_r2`` [-], ``rmse`` and ``sse`` (in the units of y and y^2). A fit that stops
        before converging is returned with ``converged=False`` and the reason in ``message``.

    Raises
    ------
    FitError
        For data that cannot be fitted (too few points, non-finite values, bad bounds).

    Examples
    --------
    >>> import numpy as np
    >>> from evenergy import fit_curve
    >>> p_mech_w = np.linspace(-20e3, 20e3, 41)
    >>> p_batt_w = 1.1 * p_mech_w + 800.0 + 50.0 * np.sin(p_mech_w)
    >>> fit = fit_curve(p_mech_w, p_batt_w, "poly1")
    >>> fit.names, [round(float(v), 2) for v in fit.values]
    (('p1', 'p2'), [1.1, 800.0...])
    >>> round(fit.r2, 4)
    1.0
    """
    spec = _resolve_model(model, names)
    p = spec.n_params
    x, y, w = _check_data(x, y, weights, p)
    if w is None:
        w = np.ones_like(x)
    bnds = _check_bounds(bounds, spec.names)
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise FitError(f"max_iterations: expected a positive integer, found {max_iterations!r}")
    max_iterations = int(max_iterations)
    if p0 is not None:
        p0 = np.asarray(p0, dtype=float).ravel()
        if p0.size != p or not np.all(np.isfinite(p0)):
            raise FitError(f"p0: expected {p} finite starting values ({', '.join(spec.names)}), found {p0.tolist()}")
    builtin = spec.func in (_exp1, _exp2, _poly1)
    if spec.func is _poly1:
        params, converged, message, iterations = _fit_poly1(x, y, w, bnds)
    elif builtin:
        params, converged, message, iterations = _fit_exp(spec, x, y, w, p0, bnds, max_iterations)
    else:
        params, converged, message, iterations = _fit_generic(spec, x, y, w, p0, bnds, max_iterations)

    # statistics in the original units
    sw = np.sqrt(w)
    with np.errstate(over="ignore", invalid="ignore"):
        yhat = np.asarray(spec.func(x, *params), dtype=float)
    resid = y - yhat
    sse = float(np.sum(w * resid**2))
    n = int(np.count_nonzero(w > 0))
    dof = n - p
    ybar = float(np.sum(w * y) / np.sum(w))
    sst = float(np.sum(w * (y - ybar) ** 2))
    r2 = 1.0 - sse / sst if sst > 0 else float("nan")
    adj_r2 = 1.0 - (1.0 - r2) * (n - 1) / dof if sst > 0 else float("nan")
    rmse = math.sqrt(sse / dof)
    if spec.jac is not None:
        with np.errstate(over="ignore", invalid="ignore"):
            J = np.asarray(spec.jac(x, *params), dtype=float)
    else:
        J = _numeric_jacobian(spec.func, x, params)
    J = J * sw[:, None]
    if not np.all(np.isfinite(J)) or not np.isfinite(sse):
        raise FitError(
            f"model '{spec.name}': the fitted curve is not finite on the data (coefficients {params.tolist()})"
        )
    cov, cond = _covariance(J, sse, dof)
    if not np.isfinite(cond):
        message += "; the Jacobian is rank deficient at the solution: coefficients are not identifiable, bounds are NaN"
    elif cond > _ILL_CONDITIONED:
        message += (
            f"; the Jacobian is nearly rank deficient (condition number {cond:.2g}): the data do not "
            "determine the coefficients separately, their bounds are very wide"
        )
    half = _t_quantile(CONFIDENCE_LEVEL, dof) * np.sqrt(np.diag(cov))
    return FitResult(
        model=spec.name,
        names=spec.names,
        values=params,
        lower=params - half,
        upper=params + half,
        covariance=cov,
        sse=sse,
        r2=r2,
        adj_r2=adj_r2,
        rmse=rmse,
        dof=dof,
        n=n,
        converged=converged,
        message=message,
        iterations=iterations,
        expression=spec.expression,
        _func=spec.func,
        _jac=spec.jac,
    )


# ----------------------------------------------------------------------------------------------
# files and figures


def load_xy(path, x_column: str, y_column: str, dropna: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Read two numeric columns of a CSV or Parquet file.

    A missing column raises FitError naming the file, the column and the columns available;
    non-numeric or missing values raise FitError naming the rows, unless ``dropna`` drops rows
    where either value is missing or non-finite.
    """
    import pandas as pd

    path = Path(path)
    if not path.exists():
        raise FitError(f"{path}: file not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".parquet":
            import pyarrow.parquet as pq

            schema_names = pq.read_schema(path).names
            missing = [c for c in (x_column, y_column) if c not in schema_names]
            if missing:
                raise FitError(
                    f"{path}: no column '{missing[0]}'; columns available: {', '.join(map(str, schema_names))}"
                )
            df = pd.read_parquet(path, columns=list(dict.fromkeys([x_column, y_column])))
        elif suffix in (".csv", ".txt", ".tsv"):
            df = pd.read_csv(path, sep="\t" if suffix == ".tsv" else ",")
        else:
            raise FitError(f"{path}: expected a .csv or .parquet file, found suffix '{path.suffix}'")
    except FitError:
        raise
    except Exception as exc:  # parser errors of pandas / pyarrow
        raise FitError(f"{path}: cannot read the table ({type(exc).__name__}: {exc})") from None
    for c in (x_column, y_column):
        if c not in df.columns:
            raise FitError(f"{path}: no column '{c}'; columns available: {', '.join(map(str, df.columns))}")
    header_rows = 1 if suffix != ".parquet" else 0

    def column(c):
        s = pd.to_numeric(df[c], errors="coerce").to_numpy(dtype=float)
        return s

    xv, yv = column(x_column), column(y_column)
    bad = ~np.isfinite(xv) | ~np.isfinite(yv)
    if bad.any():
        if dropna:
            xv, yv = xv[~bad], yv[~bad]
        else:
            rows = np.flatnonzero(bad) + header_rows + 1
            shown = ", ".join(str(r) for r in rows[:5]) + (f", ... ({rows.size - 5} more)" if rows.size > 5 else "")
            kind = "line" if header_rows else "row"
            raise FitError(
                f"{path}, columns '{x_column}'/'{y_column}': expected finite numbers, found {int(bad.sum())} "
                f"missing or non-numeric values at {kind} {shown} (use --dropna to skip them)"
            )
    return xv, yv


def plot_fit(result: FitResult, x, y, path, x_label: str = "x", y_label: str = "y", band: str = "observation") -> Path:
    """Save a figure: data, fitted curve and its 95 % prediction (or confidence) band."""
    from evenergy._util.figures import save_figure, subplots

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    grid = np.linspace(x.min(), x.max(), 400)
    lo, hi = result.predict_interval(grid, kind=band)
    pct = int(round(result.level * 100))
    fig, ax = subplots(figsize=(7, 4.5))
    ax.scatter(x, y, s=6, alpha=0.5, color="tab:blue", label="data", rasterized=x.size > 5000)
    ax.plot(grid, result.predict(grid), color="tab:red", lw=1.8, label=f"{result.model} fit (R² = {result.r2:.4f})")
    what = "prediction" if band == "observation" else "confidence"
    ax.fill_between(grid, lo, hi, color="tab:red", alpha=0.2, label=f"{pct} % {what} band")
    ax.set_xlabel(x_label)
    ax.set_ylabel(y_label)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    return save_figure(fig, path, dpi=120, make_parent=True)
