"""A Gaussian-process model of the objective over a parameter space (theory.md (56)): what the
"bayes" optimiser proposes points from and what the intervals of a calibration are read from.

The model (scikit-learn's ``GaussianProcessRegressor``; chosen over BoTorch because it needs
no PyTorch — ~40 MB against ~1 GB installed — and fits the few hundred points a calibration
has in milliseconds):

* inputs: the search coordinates (log10 for log-scale parameters) scaled to the unit cube;
* output: y = ln(J + ε), ε = 10⁻³ × the smallest positive J (J spans decades, and the log turns
  the product-like structure of a valley into a sum);
* kernel: c · Matérn-5/2 with one length scale per parameter (ARD), plus a white-noise term
  fitted with it (the objective's ruggedness: one granule's chaotic breakage);
* per-point noise: an ensemble point's J is a mean over K granules with standard error
  SE = s_J/√K; its variance in y is (SE / (J + ε))² and enters as that point's own noise.

:meth:`Surrogate.predict` gives the mean and standard deviation of the *latent* y (the noise
terms excluded), so that the model's uncertainty shrinks where points are dense.  A failed
evaluation (+inf) enters as the largest finite y seen (a very bad point, not a hole).
"""
from __future__ import annotations

import math
import warnings

import numpy as np

from .. import _validate as V

#: bounds of the fitted hyper-parameters (unit-cube inputs, standardised y)
LENGTH_BOUNDS = (1e-2, 1.0)         # at most the box: the model never calls the unexplored flat
AMPLITUDE_BOUNDS = (0.3, 1e3)       # in units of the standardised y (whose scale is ≥ Y_SCALE_MIN)
Y_SCALE_MIN = 1.0                   # ln J: a calibration's J varies by a factor e or more over its box
NOISE_BOUNDS = (1e-8, 1.0)
MAX_POINTS = 600          # the model is fitted on at most this many points (the best and a sample)


def one_blas_thread():
    """A context in which BLAS/LAPACK run on one thread: the model's matrices are small (a few
    hundred points), a threaded BLAS beside busy simulation workers spins instead of working
    (measured: 2.5 × slower), and one thread makes its sums the same whatever the machine's
    core count — so a study resumed elsewhere proposes the same points."""
    from threadpoolctl import threadpool_limits
    return threadpool_limits(limits=1)


def _gp_classes():
    try:
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel
    except ImportError:            # pragma: no cover - a dependency of the package
        raise V.ParameterError("the surrogate model needs scikit-learn: pip install scikit-learn") from None
    return GaussianProcessRegressor, ConstantKernel, Matern, WhiteKernel


class Surrogate:
    """The model of J over the box ``[lb, ub]`` (search coordinates) from points ``X`` (m, d),
    objectives ``f`` (m,) and standard errors ``se`` (m,; NaN or None: unknown).  ``seed`` fixes
    the restarts of the hyper-parameter fit."""

    def __init__(self, lb, ub, X, f, se=None, seed: int = 0, restarts: int = 2):
        self.lb = np.asarray(lb, float)
        self.ub = np.asarray(ub, float)
        X = np.atleast_2d(np.asarray(X, float))
        f = np.asarray(f, float).reshape(-1)
        if len(X) != len(f) or len(f) < 2:
            raise V.ParameterError(f"surrogate: needs ≥ 2 points with one objective each, got {len(X)} and {len(f)}")
        se = np.full(len(f), np.nan) if se is None else np.asarray(se, float).reshape(-1)
        self.X, self.f, self.se = X, f, se
        finite = np.isfinite(f)
        if not np.any(finite):
            raise V.ParameterError("surrogate: every evaluation failed (J = +inf): nothing to model")
        pos = f[finite & (f > 0)]
        self.eps = 1e-3 * float(np.min(pos)) if len(pos) else 1.0
        y = np.log(np.where(finite, f, np.nan) + self.eps)
        y = np.where(finite, y, float(np.nanmax(y)))
        rel = np.where(np.isfinite(se) & finite, se / (np.where(finite, f, 1.0) + self.eps), 0.0)
        self.point_noise = np.minimum(rel ** 2, 1.0)                 # variance of y per point
        keep = self._subset(y, seed)
        self.Z = self.unit(X[keep])
        self.y = y[keep]
        self.ym = float(np.mean(self.y))
        self.ys = max(float(np.std(self.y)), Y_SCALE_MIN)
        self.alpha = self.point_noise[keep] / self.ys ** 2 + 1e-10          # in units of the standardised y
        GPR, C, Matern, White = _gp_classes()
        d = len(self.lb)
        kernel = (C(1.0, AMPLITUDE_BOUNDS) * Matern(length_scale=np.full(d, 0.3), length_scale_bounds=LENGTH_BOUNDS,
                                               nu=2.5) + White(1e-3, NOISE_BOUNDS))
        gp = GPR(kernel=kernel, alpha=self.alpha, normalize_y=False, n_restarts_optimizer=restarts,
                 random_state=int(seed) % (2 ** 32))
        with warnings.catch_warnings():              # a hyper-parameter at its bound: not an error here
            warnings.simplefilter("ignore")
            gp.fit(self.Z, self._std(self.y))
        self.signal = gp.kernel_.k1
        self.noise = float(gp.kernel_.k2.noise_level)          # white noise, standardised units
        self._fit_latent()

    def _std(self, y):
        return (np.asarray(y, float) - self.ym) / self.ys

    def _fit_latent(self):
        """The prediction model: the fitted signal kernel, every noise term in alpha, so that
        predictions are of the latent function."""
        GPR = _gp_classes()[0]
        self._gp = GPR(kernel=self.signal, alpha=self.alpha + self.noise, normalize_y=False, optimizer=None)
        self._gp.fit(self.Z, self._std(self.y))

    def _subset(self, y, seed):
        n = len(y)
        if n <= MAX_POINTS:
            return np.arange(n)
        order = np.argsort(y, kind="stable")
        best = order[:2 * MAX_POINTS // 3]
        rest = np.sort(order[2 * MAX_POINTS // 3:])
        pick = np.random.default_rng([int(seed), 0x5A]).choice(rest, MAX_POINTS - len(best), replace=False)
        return np.sort(np.concatenate([best, pick]))

    # ------------------------------------------------------------------ coordinates
    def unit(self, X) -> np.ndarray:
        return (np.atleast_2d(np.asarray(X, float)) - self.lb) / (self.ub - self.lb)

    def search(self, Z) -> np.ndarray:
        return self.lb + np.atleast_2d(np.asarray(Z, float)) * (self.ub - self.lb)

    # ------------------------------------------------------------------ predictions
    def predict(self, X) -> tuple:
        """Mean and standard deviation of the latent y = ln(J + ε) at ``X`` (search coordinates)."""
        m, s = self._gp.predict(self.unit(X), return_std=True)
        return self.ym + self.ys * np.asarray(m, float), self.ys * np.asarray(s, float)

    def predict_J(self, X) -> np.ndarray:
        """The model's J at ``X`` [the objective's unit]: exp(mean y) − ε (its median)."""
        return np.exp(self.predict(X)[0]) - self.eps

    @property
    def noise_sd_ln(self) -> float:
        """The fitted white noise as a standard deviation of ln J."""
        return math.sqrt(self.noise) * self.ys

    @property
    def length_scales(self) -> np.ndarray:
        """Fitted length scales, as fractions of each parameter's search range."""
        return np.atleast_1d(np.asarray(self.signal.k2.length_scale, float))

    def with_point(self, x, y_ln) -> "Surrogate":
        """This model with one more (fantasy) observation y = ``y_ln`` at ``x``, hyper-parameters
        and standardisation kept (the kriging believer of a batch)."""
        s = Surrogate.__new__(Surrogate)
        s.lb, s.ub, s.eps, s.ym, s.ys = self.lb, self.ub, self.eps, self.ym, self.ys
        s.X = np.vstack([self.X, np.atleast_2d(x)])
        s.f = np.concatenate([self.f, [math.exp(y_ln) - self.eps]])
        s.se = np.concatenate([self.se, [np.nan]])
        s.point_noise = np.concatenate([self.point_noise, [0.0]])
        s.Z = np.vstack([self.Z, self.unit(x)])
        s.y = np.concatenate([self.y, [y_ln]])
        s.alpha = np.concatenate([self.alpha, [1e-10]])
        s.signal, s.noise = self.signal, self.noise
        s._fit_latent()
        return s


def expected_improvement(mean, sd, best, xi: float = 0.0) -> np.ndarray:
    """EI of a minimisation, in the units of y: E[max(best − ξ − Y, 0)], Y ~ N(mean, sd²)."""
    from scipy.stats import norm
    sd = np.maximum(np.asarray(sd, float), 1e-12)
    d = best - xi - np.asarray(mean, float)
    z = d / sd
    return d * norm.cdf(z) + sd * norm.pdf(z)
