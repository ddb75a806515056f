"""Scenes that hold several methods at once: regions owned by frameworks, plus their cross terms.

* :mod:`multiscale.coupling.region` -- what a framework supplies for one region (``framework.region``);
* :mod:`multiscale.coupling.layered` -- the layered Couette cell (two regions, one SI scene);
* :mod:`multiscale.coupling.estimate` -- interface velocity, slopes, slip, temperatures, heat flow;
* :mod:`multiscale.coupling.viscometer` -- :class:`LayeredViscometer`, the protocol;
* :mod:`multiscale.coupling.result` -- :class:`LayeredResult` (JSON, HDF5, plot);
* :mod:`multiscale.coupling.readers` -- the layered deck's ``fix ave/time`` files.
"""

__all__ = ["LayeredViscometer", "LayeredResult"]


def __getattr__(name):
    if name in __all__:
        from multiscale.coupling import viscometer

        return getattr(viscometer, name)
    raise AttributeError(name)
