"""The robot description: every number an export writes, with its source and interval.

A fit (``identify --json``) gives the lumped parameters (3.9)-(3.11) and the friction torque
``N f``; a calibration (``calibrate --json``) gives ``k = R + r`` and ``s = sx + sy``; the nominal
geometry and the mass fill what neither has. The split into bodies follows [HR2017] (3.7)-(3.11):

* ``m_pc = 8 A / k^2`` (3.9), the whole robot's mass (platform and four wheels);
* ``I_pc = 16 s^2 B / k^2`` (3.10), its yaw inertia about the vertical axis through S;
* ``I_k = C`` (3.11), each wheel's spin inertia about its axle (rollers included);
* ``N f`` with ``N = m_pc g / 4`` (3.47): the friction torque per wheel, ``f = 4 N f / (m_pc g)``.

How the totals split into platform, wheel hubs and rollers is an assumption (each wheel a disk
of radius k: mass ``2 C / k^2``, rollers a tenth of it, capped so the platform keeps a fifth of the mass and of the yaw
inertia), made so that the totals are exactly the fit's.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import os
from typing import Any

import numpy as np

import mecanum_jax
from mecanum_jax import DataError, ModelParams, OptionError

SOURCES = ("fit", "calibration", "nominal", "assumption")
"""Where a number of a [`RobotDescription`][identification.export.RobotDescription] comes from."""

WHEEL_SIGNS = ((1, 1), (1, -1), (-1, 1), (-1, -1))  # (x, y) signs of the wheel centres, 1 FL, 2 FR, 3 RL, 4 RR
ROLLERS = 12  # default rollers per wheel (see identification/export/_mjcf.py for why)
_WHEEL_YAW = 0.6  # a wheel's inertia about its vertical diameter per C (>= 1/2 for any body)
_ROLLER_SHARE = 0.1  # the rollers' share of a wheel's mass
_PLATFORM_SHARE = 0.2  # the platform keeps at least this share of the mass and of the yaw inertia
_GEOMETRY_TOLERANCE = 0.15  # a calibration whose k or s is further than this from the fit's is another robot


@dataclasses.dataclass(frozen=True)
class Quantity:
    """One number of the robot, with where it comes from.

    Attributes:
        value: the value (SI units: m, kg, kg m^2, N m, N m s/rad).
        source: one of ``SOURCES``: 'fit', 'calibration', 'nominal' or 'assumption'.
        ci95: its 95% interval ``(lo, hi)`` where the source gives one, else None.
        note: how it was obtained (an equation, a file), for the exported headers.

    Example:
        >>> from identification.export import Quantity
        >>> Quantity(0.05, "nominal").value
        0.05
    """

    value: float
    source: str
    ci95: tuple[float, float] | None = None
    note: str = ""

    def to_dict(self) -> dict[str, Any]:
        """The quantity as JSON-ready Python objects."""
        return {"value": self.value, "source": self.source,
                "ci95": list(self.ci95) if self.ci95 else None, "note": self.note}

    def text(self, unit: str) -> str:
        """``value unit (source[, 95% lo..hi][; note])``, for file headers."""
        ci = f", 95% {self.ci95[0]:.6g}..{self.ci95[1]:.6g}" if self.ci95 else ""
        note = f"; {self.note}" if self.note else ""
        return f"{self.value:.6g} {unit} ({self.source}{ci}{note})"


@dataclasses.dataclass(frozen=True)
class RobotDescription:
    """A mecanum robot as the exporters write it: geometry, bodies, friction, limits, provenance.

    Build it with [`robot_from`][identification.export.robot_from]. The totals (``mass``,
    ``yaw_inertia``, ``wheel_inertia``) are exactly what the fit says; ``wheel_mass``,
    ``wheel_yaw_inertia`` and ``roller_mass`` are assumptions chosen to keep them so.

    Attributes:
        R: hub radius [m] (roller axes lie at this distance from the axle).
        r: roller radius [m]; ``R + r = k`` is the rolling radius.
        sx: half wheelbase [m] (wheel centres at ``x = +-sx``).
        sy: half track [m] (wheel centres at ``y = +-sy``).
        g: gravity [m/s^2].
        mass: ``m_pc``, the whole robot's mass [kg] (3.7), (3.9).
        yaw_inertia: ``I_pc``, the whole robot's yaw inertia about S [kg m^2] (3.8), (3.10).
        wheel_inertia: ``I_k = C``, each wheel's spin inertia about its axle, rollers included
            [kg m^2] (3.11).
        friction_torque: ``N f``, each wheel's Coulomb friction torque [N m] (3.47) (the mean of
            the four where they differ).
        friction_per_wheel: the four wheels' ``N f`` [N m] where the fit has one per wheel
            (``Nf1`` .. ``Nf4``), else None.
        damping: viscous wheel friction ``b`` [N m s/rad] where fitted, else None.
        wheel_mass: each wheel's mass, hub and rollers [kg] (assumption).
        wheel_yaw_inertia: each wheel's inertia about its own vertical diameter [kg m^2]
            (assumption: ``0.6 C``, a disk of some width; a thin disk's ``C / 2`` is the least a
            body of spin inertia C can have).
        roller_mass: each roller's mass [kg] (assumption).
        rollers: rollers per wheel.
        torque_limit: the motors' torque limit [N m], or None (unlimited).
        combinations: ``2A+C``, ``4B+C`` [kg m^2] and ``Nf`` [N m] as the fit gives them.
        model: the model the fit used ('paper', 'rolling'), or None.
        provenance: where it came from: ``fit`` and ``calibration`` (file name, sha256 digest,
            the logs' names where the file has them; a calibration's ``noise``: its pose residuals'
            stds, window and rms speeds, the relative stds of k and s), ``tool`` (version),
            ``created`` (UTC).

    Example:
        >>> import mecanum_jax as mj
        >>> from identification.export import robot_from
        >>> robot = robot_from(nominal=mj.ModelParams.paper())
        >>> round(robot.mass.value, 6), robot.mass.source
        (3.6, 'nominal')
    """

    R: Quantity
    r: Quantity
    sx: Quantity
    sy: Quantity
    g: Quantity
    mass: Quantity
    yaw_inertia: Quantity
    wheel_inertia: Quantity
    friction_torque: Quantity
    friction_per_wheel: tuple[Quantity, Quantity, Quantity, Quantity] | None
    damping: Quantity | None
    wheel_mass: Quantity
    wheel_yaw_inertia: Quantity
    roller_mass: Quantity
    rollers: int
    torque_limit: Quantity | None
    combinations: dict[str, Quantity]
    model: str | None
    provenance: dict[str, Any]

    @property
    def k(self) -> float:
        """The rolling radius ``R + r`` [m]."""
        return self.R.value + self.r.value

    @property
    def s(self) -> float:
        """The half-sum ``sx + sy`` [m]."""
        return self.sx.value + self.sy.value

    @property
    def platform_mass(self) -> float:
        """The platform's own mass, the total less four wheels [kg]."""
        return self.mass.value - 4.0 * self.wheel_mass.value

    @property
    def platform_yaw_inertia(self) -> float:
        """The platform's own yaw inertia about S, the total less four wheels' [kg m^2]."""
        d2 = self.sx.value**2 + self.sy.value**2
        return self.yaw_inertia.value - 4.0 * (self.wheel_yaw_inertia.value + self.wheel_mass.value * d2)

    def wheel_positions(self) -> tuple[tuple[float, float], ...]:
        """The wheel centres ``(x, y)`` in the body frame [m], wheel order 1 FL, 2 FR, 3 RL, 4 RR.

        Returns:
            ``((sx, sy), (sx, -sy), (-sx, sy), (-sx, -sy))``: x forward, y to the left, the
            axles at the height ``k`` of S above the floor.
        """
        x, y = self.sx.value, self.sy.value
        return tuple((a * x, b * y) for a, b in WHEEL_SIGNS)

    def wheel_friction(self) -> tuple[float, float, float, float]:
        """Each wheel's friction torque ``N f`` [N m], wheel order 1 FL, 2 FR, 3 RL, 4 RR.

        Returns:
            ``friction_per_wheel``'s values where there are four, else ``friction_torque`` four times.
        """
        if self.friction_per_wheel is not None:
            return tuple(q.value for q in self.friction_per_wheel)
        return (self.friction_torque.value,) * 4

    def params(self) -> ModelParams:
        """The robot as ``mecanum_jax.ModelParams`` (A, B, C, f by (3.9)-(3.11), (3.47)).

        Returns:
            The lumped parameters and geometry, ``b`` where fitted.
        """
        k, s = self.k, self.s
        f = [4.0 * nf / (self.mass.value * self.g.value) for nf in self.wheel_friction()]
        f = f[0] if self.friction_per_wheel is None else f
        return ModelParams.checked(
            A=self.mass.value * k**2 / 8.0, B=self.yaw_inertia.value * k**2 / (16.0 * s**2),
            C=self.wheel_inertia.value, f=f, R=self.R.value, r=self.r.value, sx=self.sx.value,
            sy=self.sy.value, g=self.g.value,
            **({"b": self.damping.value} if self.damping is not None else {}))

    def quantities(self) -> dict[str, Quantity]:
        """Every number with its source, by name (the order the headers list them)."""
        q = {n: getattr(self, n) for n in ("R", "r", "sx", "sy", "g", "mass", "yaw_inertia", "wheel_inertia",
                                           "friction_torque", "damping", "wheel_mass", "wheel_yaw_inertia",
                                           "roller_mass", "torque_limit")}
        return {n: v for n, v in q.items() if v is not None}

    def to_dict(self) -> dict[str, Any]:
        """The description as JSON-ready Python objects."""
        return {"quantities": {n: q.to_dict() for n, q in self.quantities().items()},
                "combinations": {n: q.to_dict() for n, q in self.combinations.items()},
                "rollers": self.rollers, "model": self.model, "provenance": self.provenance}

    def header_lines(self) -> list[str]:
        """The provenance and every number with its source: the comment each exported file carries."""
        p = self.provenance
        lines = [f"written by mecanum-jax {p['tool']} on {p['created']}"]
        for key in ("fit", "calibration"):
            if key in p:
                e = p[key]
                logs = f", logs {', '.join(e['logs'])}" if e.get("logs") else ""
                lines.append(f"{key}: {e['file']} (sha256 {e['sha256'][:16]}{logs})")
            else:
                lines.append(f"{key}: none")
        if self.model:
            lines.append(f"fitted model: {self.model}")
        units = {"R": "m", "r": "m", "sx": "m", "sy": "m", "g": "m/s^2", "mass": "kg", "yaw_inertia": "kg m^2",
                 "wheel_inertia": "kg m^2", "friction_torque": "N m", "damping": "N m s/rad", "wheel_mass": "kg",
                 "wheel_yaw_inertia": "kg m^2", "roller_mass": "kg", "torque_limit": "N m"}
        for name, q in self.quantities().items():
            lines.append(f"  {name} = {q.text(units[name])}")
        for i, q in enumerate(self.friction_per_wheel or (), 1):
            lines.append(f"  friction_torque of wheel {i} = {q.text('N m')}")
        for name, q in self.combinations.items():
            lines.append(f"  {name} = {q.text('N m' if name == 'Nf' else 'kg m^2')}")
        lines.append(f"  rollers per wheel = {self.rollers} (assumption)")
        return lines


def _load(result: Any, what: str) -> tuple[dict[str, Any], dict[str, Any] | None]:
    """A result (path, JSON dict or result object) as its JSON dict, and its provenance entry."""
    if result is None:
        return {}, None
    if isinstance(result, str | os.PathLike):
        from mecanum_jax.internal import read_result_file

        path = os.fspath(result)
        d = read_result_file(path, f"--{what}").raw
        with open(path, "rb") as fh:
            digest = hashlib.sha256(fh.read()).hexdigest()
        name = os.path.basename(path)
    else:
        if isinstance(result, dict):
            d = result
        elif hasattr(result, "to_json"):
            d = json.loads(result.to_json())
        else:
            raise OptionError(what, type(result).__name__, "must be a path, a JSON dict or a result object")
        digest = hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()
        name = f"<{what} result>"
    want = what
    kind = d.get("kind") or ("calibration" if "calibration" in d else "fit")
    if kind != want:
        raise OptionError(what, name, f"is a {kind} result, not a {want} result")
    logs = d.get("calibration", {}).get("logs") if want == "calibration" else d.get("logs")
    entry = {"file": name, "sha256": digest}
    if logs:
        entry["logs"] = [os.path.basename(str(x.get("log", x)) if isinstance(x, dict) else str(x)) for x in logs]
    if want == "calibration":  # the odometry's noise, for the controller's covariances
        metrics = (d.get("calibration") or {}).get("metrics") or {}
        noise = {n: float(metrics[n]) for n in ("sigma_position_m", "sigma_heading_rad", "window_s", "vx_rms",
                                                "vy_rms") if isinstance(metrics.get(n), int | float)}
        for p in ("k", "s"):
            e = (d.get("params") or {}).get(p) or {}
            if isinstance(e.get("std"), int | float) and isinstance(e.get("value"), int | float) and e["value"] > 0:
                noise[f"{p}_relative_std"] = float(e["std"]) / float(e["value"])
        if noise:
            entry["noise"] = noise
    return d, entry


def _estimate(d: dict[str, Any], name: str, section: str = "params") -> tuple[float, tuple | None, bool] | None:
    e = (d.get(section) or {}).get(name)
    if not isinstance(e, dict) or not isinstance(e.get("value"), int | float) or not math.isfinite(e["value"]):
        return None
    ci = e.get("ci95")
    ci = (float(ci[0]), float(ci[1])) if isinstance(ci, list | tuple) and len(ci) == 2 else None
    return float(e["value"]), ci, bool(e.get("identified", True)) and not e.get("fixed", False)


def _scaled(ci, factor):
    return None if ci is None else tuple(sorted((ci[0] * factor, ci[1] * factor)))


def robot_from(
    *,
    fit: Any = None,
    calibration: Any = None,
    nominal: ModelParams | None = None,
    mass: float | None = None,
    torque: float | None = None,
    rollers: int = ROLLERS,
    wheel_mass: float | None = None,
) -> RobotDescription:
    """The robot description of a fit, a calibration and the nominal robot.

    Where each number comes from: A, B, C, ``N f`` and ``b`` from the fit (or the nominal robot
    when there is no fit); ``R + r`` and ``sx + sy`` from the calibration where it identified
    them (its ``R``, ``r``, ``sx``, ``sy``), else the fit's geometry, else the nominal's; the
    mass ``m_pc = 8 A / k^2`` from a fit that identified A (the rolling model, or a paper-model
    fit of an excited fourth mode), else from ``mass``.

    Args:
        fit: an ``identify --json`` result: its path, its JSON dict or a
            [`FitResult`][identification.FitResult]; None for the nominal robot alone.
        calibration: a ``calibrate --json`` result (path, dict or
            [`CalibrationResult`][identification.CalibrationResult]), or None.
        nominal: the nominal robot (geometry, g, and the numbers when there is no fit); default
            the paper's (``ModelParams.paper()``).
        mass: the whole robot's mass ``m_pc`` [kg]: needed when the fit did not identify A
            (a paper-model fit identifies only ``2A+C`` and ``4B+C``); then
            ``A = m_pc k^2 / 8``, ``C = (2A+C) - 2A`` and ``B = ((4B+C) - C) / 4``.
        torque: the motors' torque limit [N m], or None (unlimited).
        rollers: rollers per wheel (8 to 16).
        wheel_mass: each wheel's mass [kg] (default: the assumption of the module docstring).

    Returns:
        The [`RobotDescription`][identification.export.RobotDescription].

    Raises:
        OptionError: a file that is not such a result; a bad ``mass``, ``torque``, ``rollers``
            or ``wheel_mass``.
        DataError: a parameter the export needs that the fit did not identify; no ``mass``
            where it is needed (the message names ``--mass``); a calibration of another robot
            (its k or s more than 15% from the fit's); a split with no positive platform.

    Examples:
        >>> import mecanum_jax as mj
        >>> from identification.export import robot_from
        >>> robot = robot_from(nominal=mj.ModelParams.paper(), torque=0.5)
        >>> round(robot.mass.value, 3), robot.mass.source  # m_pc = 8 A / k^2, (3.9)
        (3.6, 'nominal')
    """
    from mecanum_jax.internal import check_int, check_positive

    for name, v in (("mass", mass), ("torque", torque), ("wheel_mass", wheel_mass)):
        if v is not None:
            check_positive(name, v)
    rollers = check_int("rollers", rollers, minimum=8, maximum=16)
    nom = ModelParams.paper() if nominal is None else nominal
    fd, fit_entry = _load(fit, "fit")
    cd, cal_entry = _load(calibration, "calibration")
    fit_name = fit_entry["file"] if fit_entry else ""

    # geometry: calibration (where identified) > fit > nominal
    geo = {}
    for g in ("R", "r", "sx", "sy"):
        geo[g] = Quantity(float(getattr(nom, g)), "nominal")
        if g in (fd.get("geometry") or {}):
            geo[g] = Quantity(float(fd["geometry"][g]), "nominal", note=f"the geometry {fit_name} was fitted with")
    if cd:
        gid = cd.get("geometry_identified") or {}
        cgeo = cd.get("geometry") or {}
        fk = geo["R"].value + geo["r"].value
        fs = geo["sx"].value + geo["sy"].value
        ck = cgeo.get("R", 0.0) + cgeo.get("r", 0.0)
        cs = cgeo.get("sx", 0.0) + cgeo.get("sy", 0.0)
        for label, a, b in (("k = R + r", ck, fk), ("s = sx + sy", cs, fs)):
            if a > 0 and not abs(a - b) <= _GEOMETRY_TOLERANCE * b:
                raise DataError(f"the calibration {cal_entry['file']} is of another robot: its {label} = "
                                f"{a:.4g} m, the fit's {b:.4g} m (more than {_GEOMETRY_TOLERANCE:.0%} apart)")
        for g, other, p in (("R", "r", "k"), ("sx", "sy", "s")):
            if gid.get(g) and g in cgeo and other in cgeo:  # the calibration's k (s); its split is nominal
                est = _estimate(cd, p)
                ci = (est[1][0] - cgeo[other], est[1][1] - cgeo[other]) if est and est[1] else None
                geo[g] = Quantity(float(cgeo[g]), "calibration", ci, f"{p} - {other} from {cal_entry['file']}")
                geo[other] = Quantity(float(cgeo[other]), "nominal", note=f"the split of {p} in {cal_entry['file']}")
    k = geo["R"].value + geo["r"].value
    s = geo["sx"].value + geo["sy"].value
    g_val = float(nom.g)

    combos: dict[str, Quantity] = {}
    if fd:
        est = {n: _estimate(fd, n) for n in ("A", "B", "C", "f", "b")}
        wheels = [_estimate(fd, f"Nf{i}", "combinations") for i in range(1, 5)]
        per_wheel = None
        if _estimate(fd, "Nf", "combinations") is None and all(w is not None and w[2] for w in wheels):
            per_wheel = tuple(Quantity(w[0], "fit", w[1], f"N f of wheel {i}") for i, w in enumerate(wheels, 1))
            fd = {**fd, "combinations": {**fd["combinations"], "Nf": {  # the mean, for N and f
                "value": sum(w[0] for w in wheels) / 4.0, "ci95": None, "identified": True}}}
        comb = {n: _estimate(fd, n, "combinations") for n in ("2A+C", "4B+C", "Nf")}
        for n, e in comb.items():
            if e is None or not e[2]:
                raise DataError(f"the fit {fit_name} did not identify {n}, which the export needs")
            combos[n] = Quantity(e[0], "fit", e[1])
        a_ok = est["A"] is not None and est["A"][2] and est["C"] is not None and est["C"][2]
        if mass is not None:
            m_pc = Quantity(float(mass), "nominal", note="given")
            A = mass * k**2 / 8.0  # (3.9)
            C = combos["2A+C"].value - 2.0 * A
            ci_c = combos["2A+C"].ci95 and tuple(x - 2.0 * A for x in combos["2A+C"].ci95)
            C_note = "(2A+C) - 2A with A = m_pc k^2/8 of the given mass"
        elif a_ok:
            A = est["A"][0]
            m_pc = Quantity(8.0 * A / k**2, "fit", _scaled(est["A"][1], 8.0 / k**2), "8 A / k^2 (3.9)")
            C, ci_c = est["C"][0], est["C"][1]
            C_note = "C (3.11)"
        else:
            raise DataError(f"the fit {fit_name} ({fd.get('model', '?')} model) did not identify A and C apart: "
                            "give the robot's mass with --mass (mass=) to split 2A+C")
        if C <= 0:
            raise DataError(f"the mass {m_pc.value:.4g} kg leaves no wheel inertia: 2A = {2 * A:.4g} >= "
                            f"2A+C = {combos['2A+C'].value:.4g} kg m^2 (check --mass)")
        B = (combos["4B+C"].value - C) / 4.0
        if B <= 0:
            raise DataError(f"the split leaves no yaw inertia: C = {C:.4g} >= 4B+C = {combos['4B+C'].value:.4g} "
                            "kg m^2 (check --mass)")
        ci_b = combos["4B+C"].ci95 and tuple((x - C) / 4.0 for x in combos["4B+C"].ci95)
        if mass is None and est["B"] is not None and est["B"][2]:
            B, ci_b = est["B"][0], est["B"][1]
        I_pc = Quantity(16.0 * s**2 * B / k**2, "fit", _scaled(ci_b, 16.0 * s**2 / k**2),
                        "16 s^2 B / k^2 (3.10), B = ((4B+C) - C)/4")
        I_k = Quantity(C, "fit", ci_c, C_note)
        Nf = combos["Nf"]
        Nf = Quantity(Nf.value, "fit", Nf.ci95, "N f per wheel, N = m_pc g/4 (3.47)" if per_wheel is None
                      else "the mean of the four wheels' N f")
        b = est["b"]
        damping = Quantity(b[0], "fit", b[1]) if b is not None and b[2] else None
        model = fd.get("model")
    else:
        p = nom
        m_nom = 8.0 * float(p.A) / k**2
        if mass is not None:
            m_nom = float(mass)
        m_pc = Quantity(m_nom, "nominal", note="given" if mass is not None else "8 A / k^2 (3.9)")
        I_pc = Quantity(16.0 * s**2 * float(p.B) / k**2, "nominal", note="16 s^2 B / k^2 (3.10)")
        I_k = Quantity(float(p.C), "nominal", note="C (3.11)")
        f = float(_mean(p.f))
        Nf = Quantity(m_nom * g_val / 4.0 * f, "nominal", note="N f, N = m_pc g/4 (3.47)")
        damping = None if p.b is None else Quantity(float(_mean(p.b)), "nominal")
        model = None
        per_wheel = None
        if np.ndim(p.f) == 1:
            per_wheel = tuple(Quantity(m_nom * g_val / 4.0 * float(fi), "nominal", note=f"N f of wheel {i}")
                              for i, fi in enumerate(np.asarray(p.f, dtype=float), 1))
        A = m_nom * k**2 / 8.0
        combos = {"2A+C": Quantity(2 * A + I_k.value, "nominal"),
                  "4B+C": Quantity(I_pc.value * k**2 / (4 * s**2) + I_k.value, "nominal"),
                  "Nf": Quantity(Nf.value, "nominal")}

    # the split (assumption): each wheel a thin disk of radius k, capped so the platform keeps a share
    C = I_k.value
    wyaw = _WHEEL_YAW * C
    d2 = geo["sx"].value ** 2 + geo["sy"].value ** 2
    cap = min((1.0 - _PLATFORM_SHARE) * m_pc.value / 4.0,
              ((1.0 - _PLATFORM_SHARE) * I_pc.value / 4.0 - wyaw) / d2)
    if wheel_mass is None:
        if cap <= 0:
            raise DataError(f"the yaw inertia I_pc = {I_pc.value:.4g} kg m^2 is too small for four wheels of spin "
                            f"inertia C = {C:.4g} kg m^2 at {math.sqrt(d2):.3g} m from S: no physical split")
        wm = Quantity(min(2.0 * C / k**2, cap), "assumption", note="a disk of radius k (2 C / k^2), capped so the "
                      f"platform keeps {_PLATFORM_SHARE:.0%} of the mass and yaw inertia")
    else:
        wm = Quantity(float(wheel_mass), "nominal", note="given")
    out_mass = m_pc.value - 4 * wm.value
    out_yaw = I_pc.value - 4 * (wyaw + wm.value * d2)
    if out_mass <= 0 or out_yaw <= 0:
        raise DataError(f"wheel mass {wm.value:.4g} kg leaves the platform {out_mass:.4g} kg and yaw inertia "
                        f"{out_yaw:.4g} kg m^2: both must be positive")
    roller_mass = Quantity(_ROLLER_SHARE * wm.value / rollers, "assumption",
                           note=f"the rollers together {_ROLLER_SHARE:.0%} of the wheel's mass")
    tq = None if torque is None else Quantity(float(torque), "nominal", note="given")
    prov: dict[str, Any] = {"tool": mecanum_jax.__version__,
                            "created": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")}
    if fit_entry:
        prov["fit"] = fit_entry
    if cal_entry:
        prov["calibration"] = cal_entry
    return RobotDescription(
        R=geo["R"], r=geo["r"], sx=geo["sx"], sy=geo["sy"], g=Quantity(g_val, "nominal"), mass=m_pc,
        yaw_inertia=I_pc, wheel_inertia=I_k, friction_torque=Nf, friction_per_wheel=per_wheel, damping=damping,
        wheel_mass=wm,
        wheel_yaw_inertia=Quantity(wyaw, "assumption", note=f"{_WHEEL_YAW} C, a disk of some width"),
        roller_mass=roller_mass,
        rollers=rollers, torque_limit=tq, combinations=combos, model=model, provenance=prov)


def _mean(x) -> float:
    """The mean of a scalar or per-wheel parameter, as a Python float."""
    return float(np.mean(np.asarray(x, dtype=float)))
