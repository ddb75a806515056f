"""The real fluid a user wants to encode: density, kinematic viscosity, temperature."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from multiscale._paths import forcefields_dir

from multiscale.errors import FileFormatError, ParameterError, UnknownNameError, short_list, shorten

__all__ = ["Fluid", "named_fluids", "load_fluid"]


NAME_MAX = 200   # characters of a fluid name or source


def _positive(name: str, value, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)) and not hasattr(value, "__float__"):
        raise ParameterError(f"{name} must be a number in {unit}, got {shorten(repr(value), 60)}")
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{name} must be a finite number in {unit}, got {shorten(repr(value), 60)}") from None
    if not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{name} must be positive and finite (in {unit}), got {shorten(repr(value), 60)}")
    return v


def _text(what: str, value, empty_ok: bool = False) -> str:
    """A one-line printable label (names and sources travel into files, plots and deck comments)."""
    if not isinstance(value, str):
        raise ParameterError(f"fluid {what} must be text (a str), got {type(value).__name__}")
    if not value.strip() and not empty_ok:
        raise ParameterError(f"fluid {what} must not be empty")
    if len(value) > NAME_MAX:
        raise ParameterError(f"fluid {what} is {len(value)} characters long: keep it to {NAME_MAX} or fewer")
    if not value.isprintable():
        raise ParameterError(f"fluid {what} {shorten(repr(value), 60)} holds line breaks or control characters: "
                             "give one line of printable text")
    return value


@dataclass(frozen=True)
class Fluid:
    """A real Newtonian fluid (SI units).

    Parameters
    ----------
    name : str
        Label (e.g. ``"water"``).
    density : float
        Mass density :math:`\\rho` in kg/m³.
    kinematic_viscosity : float
        :math:`\\nu = \\eta/\\rho` in m²/s.
    temperature : float
        In K (used by DPD's thermal mapping), default 298.15.
    source : str
        Where the numbers come from.
    """

    name: str = "custom"
    density: float = 1000.0
    kinematic_viscosity: float = 1e-6
    temperature: float = 298.15
    source: str = "user input"
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "name", _text("name", self.name))
        object.__setattr__(self, "source", _text("source", self.source, empty_ok=True))
        if not isinstance(self.extra, dict):
            raise ParameterError(f"fluid extra must be a dict, got {type(self.extra).__name__}")
        object.__setattr__(self, "density", _positive("density", self.density, "kg/m^3"))
        object.__setattr__(self, "kinematic_viscosity",
                           _positive("kinematic viscosity", self.kinematic_viscosity, "m^2/s"))
        object.__setattr__(self, "temperature", _positive("temperature", self.temperature, "K"))

    @property
    def dynamic_viscosity(self) -> float:
        """:math:`\\eta = \\rho\\nu` in Pa·s."""
        return self.density * self.kinematic_viscosity

    def as_dict(self) -> dict:
        return {"name": self.name, "density": self.density, "kinematic_viscosity": self.kinematic_viscosity,
                "temperature": self.temperature, "source": self.source}


def _fluids_table() -> dict:
    text = (forcefields_dir() / "fluids.toml").read_text()
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # pragma: no cover - shipped data
        raise FileFormatError(f"forcefields/fluids.toml is malformed: {exc}") from None


def named_fluids() -> list[str]:
    return sorted(_fluids_table())


def load_fluid(name: str) -> Fluid:
    """The named fluid from ``forcefields/fluids.toml`` (water, oil, saliva, ...)."""
    table = _fluids_table()
    if not isinstance(name, str):
        raise ParameterError(f"a fluid name must be text (a str), got {type(name).__name__}")
    if name not in table:
        raise UnknownNameError(f"unknown fluid {shorten(repr(name), 60)}; known fluids: "
                               f"{short_list(sorted(table), 12, quote=False)}")
    row = dict(table[name])
    return Fluid(name=name, density=row.pop("density"), kinematic_viscosity=row.pop("kinematic_viscosity"),
                 temperature=row.pop("temperature", 298.15), source=row.pop("source", ""), extra=row)
