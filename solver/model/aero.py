"""Quasi-steady aerodynamics of a (possibly iced) conductor section (issue 6, item 3).

Wind U blows along +y across the line. A section moving with velocity (y_dot, z_dot) sees the
relative wind V_r = (U - y_dot, -z_dot) at the angle of attack

    alpha = alpha0 + atan2(-z_dot, U - y_dot)

(alpha0: the angle of the steady wind on the section, i.e. the ice's orientation), and carries per
unit length

    F = (1/2) rho |V_r|^2 d (C_D(alpha) e_D + C_L(alpha) e_L),   e_D = V_r / |V_r|,  e_L = e_D turned +90 deg,

so F_y = (1/2) rho d |V_r| (C_D V_ry - C_L V_rz) and F_z = (1/2) rho d |V_r| (C_D V_rz + C_L V_ry).
Linearised for a small vertical velocity: F_z = F_z0 - (1/2) rho U d H z_dot with Den Hartog's
H = dC_L/dalpha + C_D at alpha0; H < 0 feeds energy into vertical motion (galloping).

Coefficient sets live in `solver/model/data/aero/NAME.toml` (or any path ending in .toml):
- kind = "table": alpha_deg, cl, cd (cm optional: the moment, docs/torsion.md), not-a-knot cubic splines;
  outside the table the end values hold (an error would stop a run at one gust).
- kind = "polynomial": cl, cd (cm) are coefficients of powers of x = alpha - alpha_ref [rad].
C_M is the moment about the conductor's axis, positive nose-up (the windward side rises), referred to
(1/2) rho U_r^2 d^2 (docs/torsion.md section 1.1); a set without cm has C_M = 0.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cached_property, lru_cache
from importlib import resources
from pathlib import Path

import numpy as np

from solver.errors import InputError


@dataclass(frozen=True)
class AeroSet:
    """Force coefficients C_L, C_D (and C_M) as functions of the angle of attack [rad]."""

    name: str
    description: str
    kind: str
    alpha_rad: tuple[float, ...] = ()  # table abscissae
    cl: tuple[float, ...] = ()
    cd: tuple[float, ...] = ()
    cm: tuple[float, ...] = ()
    alpha_ref_rad: float = 0.0  # polynomial expansion point

    @cached_property
    def _splines(self) -> dict:
        a = np.asarray(self.alpha_rad)
        from scipy.interpolate import CubicSpline  # here: a run without a table set needs no scipy

        pairs = (("cl", self.cl), ("cd", self.cd), ("cm", self.cm))
        return {k: CubicSpline(a, np.asarray(v), bc_type="not-a-knot") for k, v in pairs if v}

    def _curve(self, key: str, alpha: np.ndarray, der: int) -> np.ndarray:
        if self.kind == "polynomial":
            return _polyval(alpha - self.alpha_ref_rad, self._poly(key, der)) + 0.0 * alpha
        a = self.alpha_rad
        inside = np.clip(alpha, a[0], a[-1])
        out = self._splines[key](inside, der)
        if der:
            out = np.where(inside == alpha, out, 0.0)
        return out

    def _poly(self, key: str, der: int) -> np.ndarray:
        """A polynomial set's coefficients of `key` differentiated der times (cached)."""
        cache = self.__dict__.setdefault("_poly_cache", {})
        got = cache.get((key, der))
        if got is None:
            got = cache[(key, der)] = np.polynomial.polynomial.polyder(np.asarray(getattr(self, key), float), der)
        return got

    def coefficients(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C_L, C_D) at angles alpha [rad]."""
        alpha = np.asarray(alpha, dtype=float)
        return self._curve("cl", alpha, 0), self._curve("cd", alpha, 0)

    def moment_coefficient(self, alpha: np.ndarray, der: int = 0) -> np.ndarray:
        """C_M (or its der-th derivative) at angles alpha [rad]; zeros for a set without cm."""
        alpha = np.asarray(alpha, dtype=float)
        if not self.cm:
            return np.zeros_like(alpha)
        return self._curve("cm", alpha, der)

    def slopes(self, alpha0: float) -> dict[str, float]:
        """C_L, C_D, C_M and their first derivatives per radian at alpha0 [rad] (linear stability)."""
        a = np.asarray(alpha0, dtype=float)
        out = {k: float(self._curve(k, a, 0)) for k in ("cl", "cd")}
        out |= {f"{k}'": float(self._curve(k, a, 1)) for k in ("cl", "cd")}
        out["cm"], out["cm'"] = float(self.moment_coefficient(a)), float(self.moment_coefficient(a, 1))
        return out

    def den_hartog_H(self, alpha0: float) -> float:
        """H = dC_L/dalpha + C_D at alpha0 [rad]; negative means the section gallops."""
        a = np.asarray(alpha0, dtype=float)
        return float(self._curve("cl", a, 1) + self._curve("cd", a, 0))


def forces(
    aero: AeroSet, U: float, rho: float, d: float, alpha0: float, ydot: np.ndarray, zdot: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Aerodynamic force per length (F_y, F_z) [N/m] on sections moving at (ydot, zdot) [m/s]."""
    return forces_moment(aero, U, rho, d, alpha0, ydot, zdot, with_moment=False)[:2]


def forces_moment(
    aero: AeroSet,
    U: float,
    rho: float,
    d: float,
    alpha0: float,
    ydot: np.ndarray,
    zdot: np.ndarray,
    with_moment: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """(F_y, F_z [N/m], M [N m/m] or None) on sections moving at (ydot, zdot) [m/s]: the force law of the module
    docstring, V_r = (U - ydot, -zdot), alpha = alpha0 + atan2(-zdot, U - ydot), and M = (1/2) rho |V_r|^2 d^2
    C_M(alpha) (nose-up +, docs/torsion.md 1.1)."""
    vry = U - ydot
    vrz = -zdot
    alpha = alpha0 + np.arctan2(vrz, vry)
    cl, cd = aero.coefficients(alpha)
    speed2 = vry * vry + vrz * vrz
    q = 0.5 * rho * d * np.sqrt(speed2)
    M = 0.5 * rho * d * d * speed2 * aero.moment_coefficient(alpha) if with_moment else None
    return q * (cd * vry - cl * vrz), q * (cd * vrz + cl * vry), M


def _polyval(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """sum c_k x^k by Horner's rule (numpy's polyval without its argument checks: the sets' hot path)."""
    out = np.full(np.shape(x), c[-1] if c.size else 0.0)
    for ck in c[-2::-1]:
        out = out * x + ck
    return out


def _floats(doc: dict, key: str, where: str, required: bool) -> tuple[float, ...]:
    if key not in doc:
        if required:
            raise InputError(f"aero set {where} needs {key}")
        return ()
    raw = doc[key]
    if not isinstance(raw, list) or not raw or any(isinstance(x, bool) or not isinstance(x, int | float) for x in raw):
        raise InputError(f"aero set {where}: {key} must be a non-empty list of numbers")
    vals = tuple(float(x) for x in raw)
    if not all(math.isfinite(x) for x in vals):
        raise InputError(f"aero set {where}: {key} must hold finite numbers")
    return vals


def parse_aero(doc: dict, name: str, where: str) -> AeroSet:
    """Validate a parsed aero TOML document."""
    allowed = ("description", "kind", "alpha_deg", "alpha_ref_deg", "cl", "cd", "cm")
    for k in doc:
        if k not in allowed:
            raise InputError(f"unknown key {k!r} in aero set {where} (allowed: {', '.join(allowed)})")
    kind = doc.get("kind")
    if kind not in ("table", "polynomial"):
        raise InputError(f'aero set {where}: kind must be "table" or "polynomial", got {kind!r}')
    cl, cd = _floats(doc, "cl", where, True), _floats(doc, "cd", where, True)
    cm = _floats(doc, "cm", where, False)
    desc = str(doc.get("description", ""))
    if kind == "polynomial":
        ref = doc.get("alpha_ref_deg", 0.0)
        if isinstance(ref, bool) or not isinstance(ref, int | float) or not math.isfinite(ref):
            raise InputError(f"aero set {where}: alpha_ref_deg must be a number")
        return AeroSet(name, desc, kind, (), cl, cd, cm, math.radians(ref))
    alpha = _floats(doc, "alpha_deg", where, True)
    if len(alpha) < 4 or any(b <= a for a, b in zip(alpha[:-1], alpha[1:], strict=False)):
        raise InputError(f"aero set {where}: alpha_deg must increase strictly and have at least 4 points")
    for key, vals in (("cl", cl), ("cd", cd), ("cm", cm)):
        if vals and len(vals) != len(alpha):
            raise InputError(f"aero set {where}: {key} needs one value per alpha_deg ({len(alpha)}), got {len(vals)}")
    return AeroSet(name, desc, kind, tuple(math.radians(a) for a in alpha), cl, cd, cm)


@lru_cache(maxsize=1)
def _shipped_aero_names() -> tuple[str, ...]:
    folder = resources.files("solver.model") / "data" / "aero"
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


def shipped_aero_names() -> list[str]:
    return list(_shipped_aero_names())  # the package's files, listed once


def load_aero(name_or_path: str) -> AeroSet:
    """A shipped coefficient set by name, or a user's TOML file by path."""
    path = Path(name_or_path)
    if name_or_path.endswith(".toml"):
        if not path.is_file():
            raise InputError(f"aero file {name_or_path} does not exist")
        raw, where, name = path.read_bytes(), str(path), path.stem
    elif name_or_path in shipped_aero_names():
        raw = (resources.files("solver.model") / "data" / "aero" / f"{name_or_path}.toml").read_bytes()
        where, name = f"shipped:{name_or_path}", name_or_path
    else:
        raise InputError(
            f"unknown aero set {name_or_path!r}: give a .toml path or one of {', '.join(shipped_aero_names())}"
        )
    return _parsed(raw, name, where)


@lru_cache(maxsize=32)
def _parsed(raw: bytes, name: str, where: str) -> AeroSet:
    """The set of a file's bytes, parsed once (a stability sweep loads the same set twice a case; AeroSet is frozen)."""
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"aero set {where} is not valid TOML: {exc}") from None
    return parse_aero(doc, name, where)
