"""Discrete Dynamic Movement Primitives (thesis chapter III; Ijspeert et al. 2013).

One DMP per dimension, all dimensions handled at once (arrays of shape (T, d)).
Transformation system (thesis eq. 1-3) and canonical system (eq. 4-5)::

    tau * v' = K (g - x) - D v + f(s)        tau * x' = v        tau * s' = -alpha s
    f(s) = sum_i psi_i(s) w_i / sum_i psi_i(s) * xi(s)          psi_i(s) = exp(-h_i (s - c_i)^2)

with ``xi(s) = s (g - x0)`` when ``amplitude='goal'`` (the thesis and Ijspeert: the
forcing term scales with the movement's amplitude, so changing the goal zooms
the movement) or ``xi(s) = s`` when ``amplitude='none'``.

The target forcing term follows from a demonstration (the consistent form of
the thesis's eq. 9, whose printed version is wrong)::

    f_target = tau^2 x'' - K (g - x) + D tau x'

Weights come from one of three fits:

- ``lwr``: locally weighted regression, one weight per basis (thesis eq. 10-15):
  ``w_i = (xi^T Gamma_i f_target) / (xi^T Gamma_i xi)``;
- ``least_squares``: batch ridge regression of ``f_target`` on the normalised basis;
- ``trajectory``: ridge regression on *positions*: the DMP is linear in its
  weights, so the integrated reproduction is ``x_h(t) + Phi(t) w`` and the
  weights that reproduce the demonstration best are a least-squares problem.
  It needs no numerical derivatives, which is what makes it robust to noise.

Degenerate ``g == x0`` (a dimension that starts and ends at the same value):
with ``amplitude='goal'`` the amplitude ``g - x0`` is the divisor of every
weight. It is replaced by ``amplitude_floor`` (sign kept, + for exact zero),
so weights stay finite: huge for a tiny amplitude, exactly as the thesis's
method behaves, but never inf or NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class DmpParameters:
    """Everything that defines a DMP apart from its learned weights."""

    n_basis: int = 27
    K: float = 53000.0
    D: float = 401.0
    alpha: float = 1.0
    width: float = 3.5
    """Basis width h (thesis eq. 8). ``0`` chooses widths from the centre spacing (overlap at half height)."""
    spacing: str = 'phase'
    """``phase``: centres equally spaced in s (thesis); ``time``: equally spaced in time (Ijspeert)."""
    amplitude: str = 'goal'
    """``goal``: forcing scaled by (g - x0) (thesis eq. 1); ``none``: not scaled."""
    amplitude_floor: float = 1e-10

    def __post_init__(self):
        if self.n_basis < 1:
            raise ValueError('n_basis must be at least 1')
        if self.spacing not in ('phase', 'time'):
            raise ValueError(f'spacing must be "phase" or "time", not {self.spacing!r}')
        if self.amplitude not in ('goal', 'none'):
            raise ValueError(f'amplitude must be "goal" or "none", not {self.amplitude!r}')
        if self.alpha <= 0 or self.K < 0 or self.D < 0:
            raise ValueError('alpha must be positive, K and D non-negative')


def phase(t: np.ndarray, tau: float, alpha: float) -> np.ndarray:
    """Canonical system solution, thesis eq. 5: s(t) = exp(-alpha t / tau), t measured from the start."""
    return np.exp(-alpha * (np.asarray(t, dtype=float) - float(np.asarray(t).reshape(-1)[0])) / tau)


@dataclass(frozen=True)
class Basis:
    centers: np.ndarray
    widths: np.ndarray

    @classmethod
    def make(cls, p: DmpParameters) -> Basis:
        s_end = np.exp(-p.alpha)  # phase at t = tau
        if p.spacing == 'phase':
            centers = np.linspace(1.0, s_end, p.n_basis)
        else:
            centers = np.exp(-p.alpha * np.linspace(0.0, 1.0, p.n_basis))
        if p.width > 0:
            widths = np.full(p.n_basis, float(p.width))
        else:
            gaps = np.abs(np.diff(centers)) if p.n_basis > 1 else np.array([1.0 - s_end])
            gaps = np.append(gaps, gaps[-1])
            widths = np.log(2.0) / (0.5 * gaps) ** 2  # neighbours cross at half height
        return cls(centers, widths)

    def activations(self, s: np.ndarray) -> np.ndarray:
        """psi_i(s) for every phase value: shape (T, n_basis)."""
        return np.exp(-self.widths * (np.asarray(s)[:, None] - self.centers) ** 2)

    def normalized(self, s: np.ndarray) -> np.ndarray:
        psi = self.activations(s)
        return psi / np.maximum(psi.sum(axis=1, keepdims=True), np.finfo(float).tiny)


@dataclass
class Dmp:
    """A learned DMP: weights of shape (n_basis, d) plus the demonstration's start, goal and duration."""

    params: DmpParameters
    weights: np.ndarray
    x0: np.ndarray
    goal: np.ndarray
    tau: float
    info: dict = field(default_factory=dict)

    def forcing(self, s: np.ndarray, x0: np.ndarray | None = None, goal: np.ndarray | None = None) -> np.ndarray:
        """f(s) for each dimension (T, d), eq. 16, for an optionally changed start and goal."""
        basis = Basis.make(self.params)
        x0 = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        goal = self.goal if goal is None else np.asarray(goal, dtype=float)
        return basis.normalized(s) @ self.weights * xi(s, x0, goal, self.params)

    def reproduce(self, t: np.ndarray | None = None, n_points: int = 150, x0=None, goal=None,
                  tau: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Integrate the transformation system (eq. 17); start, goal and duration may be changed.

        Returns times and positions (T, d). Changing ``tau`` scales time (figures 45-46), changing
        ``goal`` or ``x0`` moves and, with ``amplitude='goal'``, zooms the movement (figures 47-50).
        """
        tau = self.tau if tau is None else float(tau)
        if t is None:
            t = np.linspace(0.0, tau, n_points)
        x0 = self.x0 if x0 is None else np.asarray(x0, dtype=float)
        goal = self.goal if goal is None else np.asarray(goal, dtype=float)
        f = self.forcing(phase(t, tau, self.params.alpha), x0, goal)
        return t, integrate(t, f, x0, goal, tau, self.params.K, self.params.D)


def xi(s: np.ndarray, x0: np.ndarray, goal: np.ndarray, p: DmpParameters) -> np.ndarray:
    """Forcing scale per time step and dimension: s * (g - x0) (floored) or s (eq. 11)."""
    s = np.asarray(s)[:, None]
    if p.amplitude == 'none':
        return np.broadcast_to(s, (s.shape[0], np.size(x0)))
    return s * safe_amplitude(goal - x0, p.amplitude_floor)


def safe_amplitude(a: np.ndarray, floor: float) -> np.ndarray:
    """g - x0 with magnitude at least ``floor`` (sign kept, + for exact zero): see the module docstring."""
    a = np.asarray(a, dtype=float)
    return np.where(np.abs(a) >= floor, a, np.where(a < 0, -floor, floor))


def derivatives(t: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second time derivatives by second-order central differences."""
    dx = np.gradient(x, t, axis=0, edge_order=2)
    ddx = np.gradient(dx, t, axis=0, edge_order=2)
    return dx, ddx


def forcing_target(t: np.ndarray, x: np.ndarray, p: DmpParameters) -> np.ndarray:
    """f_target = tau^2 x'' - K (g - x) + D tau x' for each dimension (T, d)."""
    tau = float(t[-1] - t[0])
    dx, ddx = derivatives(t, x)
    return tau * tau * ddx - p.K * (x[-1] - x) + p.D * tau * dx


def _step_matrices(dt: float, tau: float, K: float, D: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation (zero-order hold) of [x, v]' = A [x, v] + B u over ``dt``.

    A = [[0, 1/tau], [-K/tau, -D/tau]] and u = (K g + f) / tau enters v. Exact steps keep the
    stiff thesis parameters (K = 53000) stable at any sampling rate.
    """
    A = np.array([[0.0, 1.0 / tau], [-K / tau, -D / tau]])
    M = np.zeros((3, 3))
    M[:2, :2] = A * dt
    M[1, 2] = dt / tau
    E = expm(M)
    return E[:2, :2], E[:2, 2]


def integrate(t: np.ndarray, f: np.ndarray, x0: np.ndarray, goal: np.ndarray, tau: float, K: float,
              D: float, v0: np.ndarray | None = None) -> np.ndarray:
    """Positions (T, d) of the transformation system driven by forcing ``f`` sampled at ``t``.

    Forcing is held constant between samples (zero-order hold) and each step is exact.
    """
    t = np.asarray(t, dtype=float)
    d = f.shape[1]
    x = np.array(x0, dtype=float).reshape(d)
    v = np.zeros(d) if v0 is None else np.array(v0, dtype=float).reshape(d)
    out = np.empty((t.size, d))
    out[0] = x
    dts = np.diff(t)
    cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
    for k, dt in enumerate(dts):
        key = round(float(dt), 12)
        if key not in cache:
            cache[key] = _step_matrices(float(dt), tau, K, D)
        Phi, gam = cache[key]
        u = K * goal + f[k]
        x, v = Phi[0, 0] * x + Phi[0, 1] * v + gam[0] * u, Phi[1, 0] * x + Phi[1, 1] * v + gam[1] * u
        out[k + 1] = x
    return out


def fit_lwr(t: np.ndarray, x: np.ndarray, p: DmpParameters) -> Dmp:
    """Weights by locally weighted regression, thesis eq. 10-15."""
    t, x = _as_arrays(t, x)
    tau = float(t[-1] - t[0])
    s = phase(t, tau, p.alpha)
    psi = Basis.make(p).activations(s)                      # (T, N)
    scale = xi(s, x[0], x[-1], p)                            # (T, d)
    f = forcing_target(t, x, p)                              # (T, d)
    num = psi.T @ (scale * f)                                # (N, d)
    den = psi.T @ (scale * scale)
    w = num / np.maximum(den, np.finfo(float).tiny)
    return Dmp(p, w, x[0].copy(), x[-1].copy(), tau, {'fit': 'lwr'})


def fit_least_squares(t: np.ndarray, x: np.ndarray, p: DmpParameters, ridge: float = 1e-8) -> Dmp:
    """Weights by batch ridge regression of f_target on the normalised, scaled basis."""
    t, x = _as_arrays(t, x)
    tau = float(t[-1] - t[0])
    s = phase(t, tau, p.alpha)
    phi = Basis.make(p).normalized(s)
    scale = xi(s, x[0], x[-1], p)
    f = forcing_target(t, x, p)
    w = np.empty((p.n_basis, x.shape[1]))
    for k in range(x.shape[1]):
        A = phi * scale[:, [k]]
        w[:, k] = _ridge_solve(A, f[:, k], ridge)
    return Dmp(p, w, x[0].copy(), x[-1].copy(), tau, {'fit': 'least_squares', 'ridge': ridge})


def _ridge_solve(A: np.ndarray, b: np.ndarray, ridge: float) -> np.ndarray:
    lam = ridge * max(float(np.trace(A.T @ A)) / A.shape[1], np.finfo(float).tiny)
    return np.linalg.solve(A.T @ A + lam * np.eye(A.shape[1]), A.T @ b)


@dataclass(frozen=True)
class TrajectoryFitter:
    """Position-level least-squares fit of a DMP, precomputed for one time grid.

    The integrated DMP is linear in its parameters: ``x(t) = x0 h0(t) + g h1(t) + Phi(t) w``
    (``h0``, ``h1``: responses to the start and the goal without forcing; ``Phi``: response to
    each basis). With ``fit_endpoints`` the start and goal are estimated together with the
    weights instead of being read off the first and last sample, which a single noisy sample
    would spoil. For ``amplitude='none'`` all parameters are then one fixed linear map of the
    positions, so fitting costs one small matrix product.
    """

    params: DmpParameters
    t: np.ndarray
    ridge: float
    fit_endpoints: bool
    response: np.ndarray        # (T, N): position response to each basis with unit forcing scale
    start_response: np.ndarray  # (T,): response to x0 = 1, g = 0, f = 0
    goal_response: np.ndarray   # (T,): response to x0 = 0, g = 1, f = 0
    projector: np.ndarray       # (N [+ 2], T): ridge pseudo-inverse of the design matrix

    @classmethod
    def make(cls, t: np.ndarray, p: DmpParameters, ridge: float = 1e-3, fit_endpoints: bool = False
             ) -> TrajectoryFitter:
        t = np.asarray(t, dtype=float)
        tau = float(t[-1] - t[0])
        s = phase(t, tau, p.alpha)
        phi = Basis.make(p).normalized(s) * s[:, None]        # forcing of each basis for a unit amplitude
        zero = np.zeros(1)
        response = integrate(t, phi, np.zeros(p.n_basis), np.zeros(p.n_basis), tau, p.K, p.D)
        start = integrate(t, np.zeros((t.size, 1)), np.ones(1), zero, tau, p.K, p.D)[:, 0]
        goal = integrate(t, np.zeros((t.size, 1)), zero, np.ones(1), tau, p.K, p.D)[:, 0]
        design = np.column_stack([start, goal, response]) if fit_endpoints else response
        penalty = np.ones(design.shape[1])
        if fit_endpoints:
            penalty[:2] = 0.0                                   # only the weights are shrunk
        lam = ridge * float(np.trace(response.T @ response)) / p.n_basis
        gram = design.T @ design + lam * np.diag(penalty)
        projector = np.linalg.solve(gram, design.T)
        return cls(p, t, ridge, fit_endpoints, response, start, goal, projector)

    @property
    def design(self) -> np.ndarray:
        """Columns that map the fitted parameters to the reproduced positions."""
        if self.fit_endpoints:
            return np.column_stack([self.start_response, self.goal_response, self.response])
        return self.response

    def parameters(self, x: np.ndarray) -> np.ndarray:
        """Fitted parameters (P, d): ``[x0, g, w_1..w_N]`` with ``fit_endpoints``, else the weights.

        Weights are returned for a unit amplitude; :meth:`fit` applies the ``(g - x0)`` scaling.
        """
        x = np.asarray(x, dtype=float)
        if self.fit_endpoints:
            return self.projector @ x
        free = x - np.outer(self.start_response, x[0]) - np.outer(self.goal_response, x[-1])
        return self.projector @ free

    def fit(self, x: np.ndarray) -> Dmp:
        x = np.asarray(x, dtype=float)
        theta = self.parameters(x)
        if self.fit_endpoints:
            x0, goal, w = theta[0], theta[1], theta[2:]
        else:
            x0, goal, w = x[0], x[-1], theta
        if self.params.amplitude == 'goal':
            w = w / safe_amplitude(goal - x0, self.params.amplitude_floor)
        tau = float(self.t[-1] - self.t[0])
        return Dmp(self.params, w, np.array(x0, dtype=float), np.array(goal, dtype=float), tau,
                   {'fit': 'trajectory', 'ridge': self.ridge, 'fit_endpoints': self.fit_endpoints})


def fit_trajectory(t: np.ndarray, x: np.ndarray, p: DmpParameters, ridge: float = 1e-3,
                   fit_endpoints: bool = False) -> Dmp:
    """Weights that make the integrated DMP reproduce the demonstration in the least-squares sense."""
    t, x = _as_arrays(t, x)
    return TrajectoryFitter.make(t, p, ridge, fit_endpoints).fit(x)


FITS = {'lwr': fit_lwr, 'least_squares': fit_least_squares, 'trajectory': fit_trajectory}


def fit(t: np.ndarray, x: np.ndarray, p: DmpParameters, method: str = 'lwr', **kwargs) -> Dmp:
    try:
        return FITS[method](t, x, p, **kwargs)
    except KeyError:
        raise ValueError(f'unknown fit method {method!r}; use one of {", ".join(FITS)}') from None


def reproduction_error(x: np.ndarray, reproduced: np.ndarray) -> np.ndarray:
    """Mean absolute position error per dimension, divided by that dimension's range (section 3.2.2).

    The thesis divides by the original value at each point, which is undefined where a
    trajectory crosses zero; dividing by the range keeps its intent (a relative error).
    """
    x = np.asarray(x, dtype=float)
    rng = np.ptp(x, axis=0)
    return np.mean(np.abs(x - reproduced), axis=0) / np.where(rng > 0, rng, 1.0)


def _as_arrays(t, x) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(t, dtype=float).reshape(-1)
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    if x.shape[0] != t.size or t.size < 3:
        raise ValueError(f'need at least 3 samples with matching times, got t {t.shape} and x {x.shape}')
    return t, x

