"""Synthetic trajectories shared by the analysis tests (in-memory Universes)."""

from __future__ import annotations

import numpy as np


def memory_universe(coords, box=None, names=None, resnames=None, dt=1.0, resindex=None):
    """Universe from an (n_frames, n_atoms, 3) array via MemoryReader.

    ``box`` is a length-3 (orthorhombic, Å) or None (no periodic box).
    """
    import MDAnalysis as mda
    from MDAnalysis.coordinates.memory import MemoryReader

    coords = np.asarray(coords, dtype=np.float32)
    nf, n = coords.shape[:2]
    if resindex is None:
        resindex = np.arange(n)
    n_res = int(np.max(resindex)) + 1
    u = mda.Universe.empty(n, n_residues=n_res, atom_resindex=resindex, trajectory=False)
    dims = None
    if box is not None:
        dims = np.tile(np.r_[np.asarray(box, float), 90.0, 90.0, 90.0], (nf, 1))
    u.load_new(coords, format=MemoryReader, dimensions=dims, dt=dt)
    u.add_TopologyAttr("names", names if names is not None else ["X"] * n)
    u.add_TopologyAttr("resnames", resnames if resnames is not None else ["RES"] * n_res)
    u.add_TopologyAttr("resids", np.arange(1, n_res + 1))
    u.add_TopologyAttr("masses", np.full(n, 72.0))
    return u


def ideal_gas(n=1000, frames=100, box=30.0, seed=0, names=None):
    """Uniform random points in a cubic box (independent frames)."""
    rng = np.random.default_rng(seed)
    return memory_universe(rng.random((frames, n, 3)) * box, box=[box] * 3, names=names)


def brownian(n=1000, frames=200, box=40.0, D=0.05, dt=1.0, seed=1, wrap=True):
    """Brownian particles with diffusion coefficient ``D`` (Å²/ps), wrapped.

    Returns the universe and the unwrapped coordinates.
    """
    rng = np.random.default_rng(seed)
    steps = rng.normal(scale=np.sqrt(2 * D * dt), size=(frames, n, 3))
    steps[0] = rng.random((n, 3)) * box
    x = np.cumsum(steps, axis=0)
    xw = np.mod(x, box) if wrap else x
    return memory_universe(xw, box=[box] * 3, dt=dt), x
