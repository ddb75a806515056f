r"""Start-up plane Couette flow of two immiscible layers: the exact solution.

Geometry (distances from the wall at rest, as in the layered viscometer)::

    y = d1 + d2   ======  top wall, at U0 from t = 0
                  layer 2: rho2, nu2 (upper)
    y = d1        ------  interface: u and eta du/dy continuous
                  layer 1: rho1, nu1 (lower)
    y = 0         ======  wall at rest

Each layer obeys :math:`\rho_k \partial_t u = \eta_k \partial_y^2 u`
(:math:`\eta_k = \rho_k \nu_k`).  The steady limit is piecewise linear with
one shear stress :math:`\tau = U_0 / (d_1/\eta_1 + d_2/\eta_2)`.  The
transient :math:`w = u - u_s` is a Sturm--Liouville series

.. math::

    u(t, y) = u_s(y) + \sum_{n \ge 1} c_n \phi_n(y) e^{-\lambda_n t},

with :math:`\phi_n = \sin(k_1 y)` below the interface and
:math:`R \sin(\theta_2 + k_2 (y - d_1))` above it, :math:`k_j = s/\sqrt{\nu_j}`,
:math:`\lambda = s^2`.  The eigenvalues are found with the Prüfer angle: in a
layer the angle grows as :math:`k_j y`, at the interface continuity of
:math:`u` and :math:`\eta u'` maps :math:`\tan\theta \to (e_2/e_1)\tan\theta`
within the same branch (:math:`e_j = \rho_j\sqrt{\nu_j}`), so the end angle
:math:`\Theta(s)` is continuous and strictly increasing, lies within
:math:`\pi/2` of :math:`s(a_1 + a_2)` (:math:`a_j = d_j/\sqrt{\nu_j}`) and the
n-th eigenvalue solves :math:`\Theta(s) = n\pi` inside the bracket
:math:`((n - \tfrac12)\pi, (n + \tfrac12)\pi)/(a_1 + a_2)` -- no root is
missed or found twice, whatever the contrast.  The coefficients follow
from the weighted orthogonality and two integrations by parts
(:math:`\int \rho \phi_n u_s\,dy = -\eta_2 \phi_n'(d) U_0/\lambda_n`), so no
quadrature is needed.

For times so short that the series would need more than ``MAX_TERMS``
modes, the momentum has not left the top layer yet and the erfc image
series of a half-space at the moving wall is used (its error is far below
1e-12 there).

Time is reported in seconds when the inputs are SI; the reference
diffusion time :math:`T = (a_1 + a_2)^2` (:math:`d^2/\nu` for one fluid)
defines :math:`t^* = t/T`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq
from scipy.special import erfc

from multiscale.errors import ParameterError

__all__ = ["TwoLayerCouette"]

MAX_TERMS = 4000       # modes before the short-time (erfc) branch takes over
_EXP_CUT = 41.5        # exp(-41.5) ~ 1e-18: modes beyond it are dropped


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ParameterError(f"{name} must be a positive number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ParameterError(f"{name} must be a positive finite number, got {value!r}")
    return v


@dataclass
class TwoLayerCouette:
    """Exact start-up Couette flow of two layers between a wall at rest and a wall started at U0.

    Parameters
    ----------
    d1, d2 : float
        Thickness of the lower layer (on the wall at rest) and of the upper layer (m).
    rho1, nu1 : float
        Mass density (kg/m³) and kinematic viscosity (m²/s) of the lower layer.
    rho2, nu2 : float
        The same for the upper layer.
    U0 : float
        Speed of the top wall from t = 0 (m/s); may be negative.

    Attributes
    ----------
    tau : float
        Steady shear stress :math:`U_0/(d_1/\\eta_1 + d_2/\\eta_2)` (Pa).
    time_scale : float
        :math:`T = (d_1/\\sqrt{\\nu_1} + d_2/\\sqrt{\\nu_2})^2` (s); ``t* = t/T``.
    half_time : float
        Time (s) at which the interface velocity reaches half its steady value.
    """

    d1: float
    d2: float
    rho1: float
    nu1: float
    rho2: float
    nu2: float
    U0: float = 1.0
    _cache: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        for name in ("d1", "d2", "rho1", "nu1", "rho2", "nu2"):
            setattr(self, name, _positive(name, getattr(self, name)))
        if isinstance(self.U0, bool) or not math.isfinite(float(self.U0)):
            raise ParameterError(f"U0 must be a finite number, got {self.U0!r}")
        self.U0 = float(self.U0)
        self.eta1, self.eta2 = self.rho1 * self.nu1, self.rho2 * self.nu2
        self.e1, self.e2 = self.rho1 * math.sqrt(self.nu1), self.rho2 * math.sqrt(self.nu2)
        self.a1, self.a2 = self.d1 / math.sqrt(self.nu1), self.d2 / math.sqrt(self.nu2)
        self.d = self.d1 + self.d2
        self.tau = self.U0 / (self.d1 / self.eta1 + self.d2 / self.eta2)
        self.time_scale = (self.a1 + self.a2) ** 2

    # ----------------------------------------------------------- steady state
    @property
    def u_interface_steady(self) -> float:
        """Steady interface velocity :math:`\\tau d_1/\\eta_1` (m/s)."""
        return self.tau * self.d1 / self.eta1

    @property
    def slope_ratio(self) -> float:
        """Steady (du/dy lower)/(du/dy upper) = eta2/eta1."""
        return self.eta2 / self.eta1

    def steady(self, y):
        """Steady velocity (m/s) at heights *y* (m, from the wall at rest), piecewise linear."""
        y = self._check_y(y)
        out = np.where(y <= self.d1, self.tau * y / self.eta1,
                       self.u_interface_steady + self.tau * (y - self.d1) / self.eta2)
        return out[()] if out.ndim == 0 else out

    # ------------------------------------------------------------ eigenmodes
    def _theta_end(self, s: float) -> float:
        th1 = s * self.a1
        m = math.floor(th1 / math.pi + 0.5)
        phi = th1 - m * math.pi                     # in [-pi/2, pi/2): cos >= 0
        th2 = m * math.pi + math.atan2(self.e2 * math.sin(phi), self.e1 * math.cos(phi))
        return th2 + s * self.a2

    def _modes(self, n: int):
        """First *n* eigenpairs: s, theta2 (angle just above the interface), R, c (coefficient)."""
        have = self._cache.get("n", 0)
        if n > have:
            A = self.a1 + self.a2
            s_new = np.empty(n - have)
            for i, k in enumerate(range(have + 1, n + 1)):
                lo, hi = (k - 0.5) * math.pi / A, (k + 0.5) * math.pi / A
                s_new[i] = brentq(lambda s: self._theta_end(s) - k * math.pi, lo, hi, xtol=1e-16 * hi, rtol=8.9e-16,
                                  maxiter=200)
            s = np.concatenate([self._cache.get("s", np.zeros(0)), s_new])
            th1 = s * self.a1
            m = np.floor(th1 / np.pi + 0.5)
            phi = th1 - m * np.pi
            th2 = m * np.pi + np.arctan2(self.e2 * np.sin(phi), self.e1 * np.cos(phi))
            R = np.sqrt(np.sin(th1) ** 2 + (self.e1 / self.e2) ** 2 * np.cos(th1) ** 2)
            k1, k2 = s / math.sqrt(self.nu1), s / math.sqrt(self.nu2)
            nn = np.arange(1, n + 1)
            norm = (self.rho1 * (0.5 * self.d1 - np.sin(2 * th1) / (4 * k1))
                    + self.rho2 * R ** 2 * (0.5 * self.d2 + np.sin(2 * th2) / (4 * k2)))
            # int rho phi u_s dy = -eta2 phi'(d) U0 / lambda, phi'(d) = R k2 cos(n pi)
            c = self.eta2 * R * k2 * np.where(nn % 2 == 0, 1.0, -1.0) * self.U0 / (s ** 2 * norm)
            self._cache.update(n=n, s=s, th2=th2, R=R, c=c, k1=k1, k2=k2)
        sl = slice(0, n)
        return tuple(self._cache[k][sl] for k in ("s", "th2", "R", "c", "k1", "k2"))

    def eigenvalues(self, n: int) -> np.ndarray:
        """The first *n* decay rates :math:`\\lambda_n` (1/s)."""
        return self._modes(int(n))[0] ** 2

    # --------------------------------------------------------------- velocity
    def _check_y(self, y) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        tol = 1e-12 * self.d
        if not np.all(np.isfinite(y)) or np.any(y < -tol) or np.any(y > self.d + tol):
            raise ParameterError(f"y must lie in [0, {self.d:.6g}] (m from the wall at rest)")
        return np.clip(y, 0.0, self.d)

    def _terms_for(self, t_min: float) -> int:
        s_needed = math.sqrt(_EXP_CUT / t_min)
        return int(math.ceil(s_needed * (self.a1 + self.a2) / math.pi + 1.0)) + 1

    def _series(self, t: np.ndarray, y: np.ndarray, n: int) -> np.ndarray:
        s, th2, R, c, k1, k2 = self._modes(n)
        lower = y[:, None] <= self.d1
        phi = np.where(lower, np.sin(np.multiply.outer(y, k1)),
                       R * np.sin(th2 + np.multiply.outer(y - self.d1, k2)))
        decay = np.exp(-np.multiply.outer(t, s ** 2))
        return self.steady(y) + np.einsum("ij,ij->i", decay * c, phi)

    def _short_time(self, t: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Half-space image solution at the moving wall (the front has not reached the interface)."""
        z = (self.d - y) / (2.0 * np.sqrt(self.nu2 * t))
        return np.where(y >= self.d1, self.U0 * erfc(z), 0.0)

    def velocity(self, t, y):
        """Exact velocity u(t, y) (m/s); *t* (s, >= 0) and *y* (m, from the wall at rest) broadcast."""
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)) or np.any(t < 0):
            raise ParameterError("times must be finite and >= 0 (s since the wall started)")
        y = self._check_y(y)
        tb, yb = np.broadcast_arrays(t, y)
        tf, yf = tb.ravel(), yb.ravel()
        out = np.zeros(tf.shape)
        pos = tf > 0
        if np.any(pos):
            t_cut = _EXP_CUT / ((MAX_TERMS - 2) * math.pi / (self.a1 + self.a2)) ** 2
            short = pos & (tf < t_cut)
            long_ = pos & ~short
            if np.any(long_):
                n = self._terms_for(float(tf[long_].min()))
                out[long_] = self._series(tf[long_], yf[long_], n)
            if np.any(short):
                out[short] = self._short_time(tf[short], yf[short])
        out[~pos] = np.where(yf[~pos] >= self.d, self.U0, 0.0)
        out = out.reshape(tb.shape)
        return out[()] if out.ndim == 0 else out

    def velocity_star(self, t_star, y_star):
        """u/U0 at t* = t/T and y* = y/d (both dimensionless; y* from the wall at rest)."""
        return np.asarray(self.velocity(np.asarray(t_star) * self.time_scale, np.asarray(y_star) * self.d)) / self.U0

    def interface_velocity(self, t):
        """Velocity of the interface u(t, d1) (m/s)."""
        return self.velocity(t, self.d1)

    @property
    def half_time(self) -> float:
        """Time (s) at which the interface velocity reaches half its steady value."""
        if "half" not in self._cache:
            target = 0.5 * self.u_interface_steady
            f = lambda t: float(self.interface_velocity(t)) - target  # noqa: E731
            T = self.time_scale
            self._cache["half"] = brentq(f, 1e-8 * T, 10 * T, xtol=1e-16 * T, rtol=1e-14)
        return self._cache["half"]

    @property
    def steady_time(self) -> float:
        """Time (s) after which the slowest mode is below 0.3 % of U0 (exp(-lambda1 t) c1 < 0.003 U0)."""
        s, _, _, c, _, _ = self._modes(1)
        return float(math.log(max(abs(c[0]) / abs(self.U0), 1e-300) / 0.003) / s[0] ** 2)

    @classmethod
    def from_metadata(cls, meta) -> "TwoLayerCouette":
        """The cell again from :meth:`metadata` (or any mapping holding its inputs d1, d2, rho1, nu1, rho2, nu2, U0)."""
        return cls(*(float(meta[k]) for k in ("d1", "d2", "rho1", "nu1", "rho2", "nu2", "U0")))

    def metadata(self) -> dict:
        """Inputs and derived quantities, with units."""
        return {"d1": self.d1, "d2": self.d2, "rho1": self.rho1, "nu1": self.nu1, "rho2": self.rho2,
                "nu2": self.nu2, "U0": self.U0, "eta1": self.eta1, "eta2": self.eta2, "tau": self.tau,
                "interface_velocity_steady": self.u_interface_steady, "slope_ratio": self.slope_ratio,
                "time_scale": self.time_scale, "half_time": self.half_time,
                "units": {"d1": "m", "d2": "m", "rho1": "kg/m^3", "rho2": "kg/m^3", "nu1": "m^2/s", "nu2": "m^2/s",
                          "U0": "m/s", "eta1": "Pa s", "eta2": "Pa s", "tau": "Pa",
                          "interface_velocity_steady": "m/s", "slope_ratio": "-", "time_scale": "s",
                          "half_time": "s"}}
