"""The layered viscometer's result: the viscometer result plus the interface estimates and the exact two-layer flow."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from multiscale.viscometer import ViscometerResult

__all__ = ["LayeredResult", "LAYERED_KEYS"]

#: JSON keys of a layered result beyond the viscometer's (issue 13)
LAYERED_KEYS = ("interface_velocity", "interface_velocity_exact", "slope_ratio", "slope_ratio_exact",
                "interface_slip", "temperature_lower", "temperature_upper", "heat_flow")


@dataclass
class LayeredResult(ViscometerResult):
    """A :class:`ViscometerResult` with the layered cell's estimates (``layered``) and exact solution."""

    layered: dict = field(default_factory=dict)
    two_layer: object = None

    def as_dict(self) -> dict:
        d = super().as_dict()
        d.update({k: self.layered.get(k) for k in LAYERED_KEYS})
        d["layered"] = {k: v for k, v in self.layered.items() if k not in LAYERED_KEYS and not isinstance(v, np.ndarray)}
        return d

    def save(self, path):
        from multiscale.results import provenance, save_h5

        y = self.gap * (1.0 - self.y_star)
        exact = (np.array([self.two_layer.velocity(t, y) for t in self.t]) / self.wall_speed if len(self.t)
                 else np.zeros((0, len(y))))
        data = {
            "result": {k: v for k, v in self.as_dict().items() if k not in ("params", "fluid")},
            "params": {k: dict(v) for k, v in self.params.items()},
            "fluid": {k: dict(v or {}) for k, v in (self.fluid or {}).items()},
            "profiles": {"t": self.t, "y": y, "y_star": self.y_star, "u_star": self.u_star, "density": self.density,
                         "u_star_exact_two_layer": exact},
            "layered": {k: v for k, v in self.layered.items() if isinstance(v, np.ndarray)},
            "exact": self.two_layer.metadata(),
            "plan": self.plan,
            "deck": {"text": self.deck},
        }
        return save_h5(path, data, provenance=provenance(seeds=self.extra.get("seeds"), framework="layered",
                                                        wall_time=self.wall_time, deck=self.deck))

    def plot(self, ax=None, path=None):
        """Both layers' profiles over the exact two-layer curves (interface marked); temperatures; u(t) at the interface."""
        from multiscale.coupling.plot import layered_figure

        axes = layered_figure(self, ax=ax)
        if path is not None:
            axes[0].figure.savefig(path, dpi=120, bbox_inches="tight")
        return axes
