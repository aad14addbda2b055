"""Experiment description: the chain, striker, LDV and trigger setup of ``experiment.toml``.

Reading is strict: an unknown section or key, a wrong type or an impossible value is a
``ValueError`` that names the file, the key and what was expected.  Nothing is evaluated.

Defaults (striker velocity, LDV angle and scale, channel names, material) come from
:mod:`ldvkit.defaults`; named materials from the simulator's one table, :data:`sim.MATERIALS`.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import defaults as _d
from ._deprecation import module_getattr, warn_deprecated

__all__ = ["Experiment", "ChainSpec", "StrikerSpec", "LDVSpec", "TriggerSpec", "read_experiment", "parse_experiment",
           "material_properties"]


def _sim_materials() -> dict:
    import sim      # lazy: numba (~1 s); `import ldvkit` (every CLI command's start-up) imports this module
    return sim.MATERIALS


def material_properties(name: str) -> tuple[float, float, float]:
    """(E in Pa, Poisson's ratio, density in kg/m^3) of a named material (:data:`sim.MATERIALS`).

    Raises
    ------
    ValueError
        For a name that is not in the table.
    """
    table = _sim_materials()
    if name not in table:
        raise ValueError(f"unknown material {name!r}; use one of {sorted(table)} or give E_Pa, nu, rho_kg_m3")
    m = table[name]
    return float(m.E), float(m.nu), float(m.rho)


# the former table of this module, now a view of sim's: name -> (E in Pa, Poisson's ratio, density in kg/m^3)
__getattr__ = module_getattr(__name__, {
    "MATERIALS": ("sim.MATERIALS (or ldvkit.experiment.material_properties(name))",
                  lambda: {k: material_properties(k) for k in _sim_materials()})})


@dataclass
class ChainSpec:
    """The chain: bead diameters (mm, bead 1 first), material, walls.

    ``diameters_mm`` is always filled (expanded from heavy/light/n_beads when given that way).
    ``E_Pa``, ``nu``, ``rho_kg_m3`` left None are those of the named ``material``
    (default :data:`ldvkit.defaults.MATERIAL`, from :data:`sim.MATERIALS`).
    """

    diameters_mm: list
    E_Pa: float | None = None
    nu: float | None = None
    rho_kg_m3: float | None = None
    material: str | None = _d.MATERIAL
    wall: bool = _d.WALL
    sensor_mass_g: float | None = None
    heavy_diameter_mm: float | None = None
    light_diameter_mm: float | None = None

    def __post_init__(self):
        if None in (self.E_Pa, self.nu, self.rho_kg_m3):
            if self.material is None:
                raise ValueError("ChainSpec: give material or all of E_Pa, nu, rho_kg_m3")
            E, nu, rho = material_properties(self.material)
            self.E_Pa = E if self.E_Pa is None else self.E_Pa
            self.nu = nu if self.nu is None else self.nu
            self.rho_kg_m3 = rho if self.rho_kg_m3 is None else self.rho_kg_m3

    @property
    def n_beads(self) -> int:
        return len(self.diameters_mm)

    def masses_kg(self):
        """Bead masses, kg (bead 1 replaced by ``sensor_mass_g`` when given)."""
        r = np.asarray(self.diameters_mm, dtype=float) * 0.5e-3
        m = 4.0 / 3.0 * math.pi * r ** 3 * self.rho_kg_m3
        if self.sensor_mass_g is not None:
            m[0] = self.sensor_mass_g * 1e-3
        return m

    def to_sim(self):
        """The equivalent :class:`sim.Chain` (rigid wall after the last bead when ``wall``)."""
        import sim      # lazy: numba (~1 s), not for import ldvkit
        mat = sim.Material(self.E_Pa, self.nu, self.rho_kg_m3)
        radii = np.asarray(self.diameters_mm, dtype=float) * 0.5e-3
        return sim.Chain(radii, material=mat, wall_left=False, wall_right=self.wall, masses=self.masses_kg())


@dataclass
class StrikerSpec:
    diameter_mm: float
    velocity_m_s: float = _d.V0_M_S

    @property
    def radius_m(self) -> float:
        return self.diameter_mm * 0.5e-3


@dataclass
class LDVSpec:
    angle_deg: float = _d.ANGLE_DEG
    scale_m_s_per_V: float = _d.SCALE_M_S_PER_V
    channel: str = _d.LDV_CHANNEL
    delay_s: float = _d.DELAY_S


@dataclass
class TriggerSpec:
    channel: str = _d.TRIGGER_CHANNEL
    polarity: int = _d.TRIGGER_POLARITY


@dataclass
class Experiment:
    """Everything ``experiment.toml`` says about one experiment."""

    chain: ChainSpec
    striker: StrikerSpec
    ldv: LDVSpec = field(default_factory=LDVSpec)
    trigger: TriggerSpec = field(default_factory=TriggerSpec)
    source: str | None = None
    extra: dict = field(default_factory=dict)   # unknown top-level sections, kept verbatim (e.g. [synth])
    checks: dict = field(default_factory=dict)  # [checks]: thresholds of the report's physics checks (ldvkit.defaults.CHECKS)
    run: dict = field(default_factory=dict)     # [run]: title, date, operator, sample, notes (shown in the report)

    @property
    def striker_mass_kg(self) -> float:
        return 4.0 / 3.0 * math.pi * self.striker.radius_m ** 3 * self.chain.rho_kg_m3

    @property
    def E0_J(self) -> float:
        """Nominal impact energy 1/2 M0 v0^2, J."""
        return 0.5 * self.striker_mass_kg * self.striker.velocity_m_s ** 2

    @property
    def striker_beta(self) -> float:
        """Hertz coefficient of the striker-bead 1 contact, N/m^1.5: a sphere of ``striker.diameter_mm``
        of the chain's material on bead 1, as :meth:`simulate` strikes it (:func:`sim.hertz_beta`)."""
        import sim      # lazy: numba (~1 s), not for import ldvkit
        mat = sim.Material(self.chain.E_Pa, self.chain.nu, self.chain.rho_kg_m3)
        return float(sim.hertz_beta(mat, self.striker.radius_m, float(self.chain.diameters_mm[0]) * 0.5e-3))

    def simulate(self, t_end: float = 2e-3, v0: float | None = None, *, as_map: bool = False, **options):
        """Simulate this experiment's chain struck by its striker (:func:`sim.simulate`).

        Parameters
        ----------
        t_end : float, s
            Simulated time after the impact.
        v0 : float, m/s, optional
            Impact velocity (default: ``striker.velocity_m_s``, the nominal one of ``experiment.toml``).
        as_map : bool
            Return a one-repetition :class:`ldvkit.SurfaceMap` (``SurfaceMap.from_result``) instead of the
            :class:`sim.Result`.
        **options
            Passed to :func:`sim.simulate` (``dt``, ``method``, ``sample_rate``, ``damping``, ``progress``, ...).

        Returns
        -------
        sim.Result or SurfaceMap
            The chain of :meth:`ChainSpec.to_sim` (beads, ``sensor_mass_g``, wall) struck at bead 1 by a
            sphere of ``striker.diameter_mm`` of the chain's material (mass :attr:`striker_mass_kg`).

        Examples
        --------
        >>> from ldvkit.experiment import parse_experiment
        >>> ex = parse_experiment('[chain]\\nmaterial = "chrome_steel"\\nheavy_diameter_mm = 19.05\\n'
        ...                       'light_diameter_mm = 15.875\\nn_beads = 20\\n[striker]\\ndiameter_mm = 19.05\\n')
        >>> res = ex.simulate(t_end=0.2e-3)
        >>> res.chain.n_beads, res.v0, round(res.striker.mass / ex.striker_mass_kg, 12)
        (20, 0.94, 1.0)
        """
        import sim      # lazy: numba (~1 s), not for import ldvkit
        if "striker" in options:
            raise TypeError("Experiment.simulate: the striker is the experiment's; set v0 (or use sim.simulate)")
        velocity = self.striker.velocity_m_s if v0 is None else float(v0)
        res = sim.simulate(self.chain.to_sim(), t_end=float(t_end),
                           striker=sim.Striker(velocity=velocity, radius=self.striker.radius_m), **options)
        if as_map:
            from .surface import SurfaceMap     # lazy: the experiment description sits below the data model (layers)
            return SurfaceMap.from_result(res)
        return res

    @classmethod
    def from_toml(cls, path) -> "Experiment":
        """Deprecated spelling of :func:`read_experiment` (removed in ldvkit 0.3)."""
        warn_deprecated("Experiment.from_toml(path)", "ldvkit.read_experiment(path)")
        return read_experiment(path)

    def to_toml(self) -> str:
        """TOML text that :func:`read_experiment` reads back to an equal Experiment."""
        c = self.chain
        lines = ["[chain]"]
        if c.material:
            lines.append(f'material = "{c.material}"')
        else:
            lines += [f"E_Pa = {c.E_Pa!r}", f"nu = {c.nu!r}", f"rho_kg_m3 = {c.rho_kg_m3!r}"]
        alt = _alternating(c.diameters_mm)
        if alt is not None:
            lines += [f"heavy_diameter_mm = {alt[0]!r}", f"light_diameter_mm = {alt[1]!r}", f"n_beads = {c.n_beads}"]
        else:
            lines.append("diameters_mm = [" + ", ".join(repr(float(d)) for d in c.diameters_mm) + "]")
        lines.append(f"wall = {'true' if c.wall else 'false'}")
        if c.sensor_mass_g is not None:
            lines.append(f"sensor_mass_g = {c.sensor_mass_g!r}")
        lines += ["", "[striker]", f"diameter_mm = {self.striker.diameter_mm!r}",
                  f"velocity_m_s = {self.striker.velocity_m_s!r}",
                  "", "[ldv]", f"angle_deg = {self.ldv.angle_deg!r}", f"scale_m_s_per_V = {self.ldv.scale_m_s_per_V!r}",
                  f"channel = {_toml_str(self.ldv.channel)}", f"delay_s = {self.ldv.delay_s!r}",
                  "", "[trigger]", f"channel = {_toml_str(self.trigger.channel)}", f"polarity = {self.trigger.polarity}"]
        for name, table in (("run", self.run), ("checks", self.checks)):
            if table:
                lines += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
        for name, table in self.extra.items():
            lines += ["", f"[{name}]"]
            for k, v in table.items():
                lines.append(f"{k} = {_toml_value(v)}")
        return "\n".join(lines) + "\n"


def _toml_str(s: str) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return _toml_str(v)


def _alternating(d):
    """(heavy, light) when `d` alternates heavy/light starting heavy (or is homogeneous), else None."""
    if len(d) == 0:
        return None
    a = d[0]
    b = d[1] if len(d) > 1 else d[0]
    if all(x == (a if i % 2 == 0 else b) for i, x in enumerate(d)) and a >= b:
        return float(a), float(b)
    return None


_SCHEMA = {
    "chain": {"material": str, "E_Pa": (int, float), "nu": (int, float), "rho_kg_m3": (int, float),
              "heavy_diameter_mm": (int, float), "light_diameter_mm": (int, float), "n_beads": int,
              "diameters_mm": list, "wall": bool, "sensor_mass_g": (int, float)},
    "striker": {"diameter_mm": (int, float), "velocity_m_s": (int, float)},
    "ldv": {"angle_deg": (int, float), "scale_m_s_per_V": (int, float), "channel": str, "delay_s": (int, float)},
    "trigger": {"channel": str, "polarity": int},
    "checks": {k: (int, float) for k in _d.CHECKS},
    "run": {"title": str, "date": object, "operator": str, "sample": str, "notes": str},
}

#: Tables other tools write into experiment.toml, kept verbatim (``Experiment.extra``), not reported as unused.
FOREIGN_TABLES = ("synth",)


def read_experiment(path) -> Experiment:
    """Read and validate ``experiment.toml``.

    Parameters
    ----------
    path : str or Path
        The TOML file (a BOM is accepted).

    Returns
    -------
    Experiment

    Raises
    ------
    ValueError
        Naming the file, the key and what was expected, for unreadable TOML, a missing
        required key, a wrong type or an out-of-range value.
    FileNotFoundError
        When the file does not exist.
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text (byte {e.start}); expected an experiment.toml") from e
    return parse_experiment(text, source=path)


def parse_experiment(text: str, source="experiment.toml") -> Experiment:
    """Validate the TOML `text` of an experiment description (see :func:`read_experiment`).

    `source` names the text in error messages and becomes ``Experiment.source``.
    """
    path = source
    text = text.removeprefix("\ufeff")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: invalid TOML: {e}") from e
    for sec in ("ldv", "trigger"):          # `channel = 1` (an integer) names channel "1"
        table = data.get(sec)
        if isinstance(table, dict) and isinstance(table.get("channel"), int) and \
                not isinstance(table["channel"], bool):
            table["channel"] = str(table["channel"])

    def err(msg):
        return ValueError(f"{path}: {msg}")

    extra = {}
    for sec, table in data.items():
        if sec not in _SCHEMA:
            if isinstance(table, dict):
                extra[sec] = table       # foreign sections (e.g. [synth]) are kept, not interpreted
                continue
            raise err(f"unknown top-level key {sec!r}; expected sections {sorted(_SCHEMA)}")
        if not isinstance(table, dict):
            raise err(f"[{sec}] must be a table")
        for k, v in table.items():
            if k not in _SCHEMA[sec]:
                raise err(f"unknown key {sec}.{k}; valid keys are {sorted(_SCHEMA[sec])}")
            want = _SCHEMA[sec][k]
            if isinstance(v, bool) and want is not bool:
                raise err(f"{sec}.{k} = {v!r}: expected a number or string, not a boolean")
            if not isinstance(v, want):
                raise err(f"{sec}.{k} = {v!r}: expected {getattr(want, '__name__', 'a number')}")
    for sec in ("chain", "striker"):
        if sec not in data:
            raise err(f"missing required section [{sec}]")

    c = data["chain"]

    def positive(sec, k, v):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise err(f"{sec}.{k} = {v!r}: expected a positive finite number")
        return float(v)

    if "material" in c:
        known = _sim_materials()
        if c["material"] not in known:
            raise err(f"chain.material = {c['material']!r}: unknown; use one of {sorted(known)} "
                      f"or give E_Pa, nu, rho_kg_m3")
        E, nu, rho = material_properties(c["material"])
        material = c["material"]
        if any(k in c for k in ("E_Pa", "nu", "rho_kg_m3")):
            raise err("give either chain.material or chain.E_Pa/nu/rho_kg_m3, not both")
    else:
        missing = [k for k in ("E_Pa", "nu", "rho_kg_m3") if k not in c]
        if missing:
            raise err(f"chain needs material = \"chrome_steel\" or all of E_Pa, nu, rho_kg_m3 (missing {missing})")
        E, nu, rho = positive("chain", "E_Pa", c["E_Pa"]), float(c["nu"]), positive("chain", "rho_kg_m3", c["rho_kg_m3"])
        if not -1.0 < nu < 0.5:
            raise err(f"chain.nu = {nu!r}: expected a Poisson ratio in (-1, 0.5)")
        material = None
    heavy = light = None
    if "diameters_mm" in c:
        if any(k in c for k in ("heavy_diameter_mm", "light_diameter_mm", "n_beads")):
            raise err("give either chain.diameters_mm or heavy_diameter_mm/light_diameter_mm/n_beads, not both")
        diam = [positive("chain", f"diameters_mm[{i}]", d) for i, d in enumerate(c["diameters_mm"])]
        if not diam:
            raise err("chain.diameters_mm is empty")
    else:
        for k in ("heavy_diameter_mm", "n_beads"):
            if k not in c:
                raise err(f"missing chain.{k} (or give chain.diameters_mm)")
        heavy = positive("chain", "heavy_diameter_mm", c["heavy_diameter_mm"])
        light = positive("chain", "light_diameter_mm", c.get("light_diameter_mm", heavy))
        n = c["n_beads"]
        if n < 1:
            raise err(f"chain.n_beads = {n}: expected at least 1")
        diam = [heavy if i % 2 == 0 else light for i in range(n)]
    sensor = c.get("sensor_mass_g")
    if sensor is not None:
        sensor = positive("chain", "sensor_mass_g", sensor)
    chain = ChainSpec(diameters_mm=diam, E_Pa=float(E), nu=float(nu), rho_kg_m3=float(rho), material=material,
                      wall=bool(c.get("wall", _d.WALL)), sensor_mass_g=sensor,
                      heavy_diameter_mm=heavy, light_diameter_mm=light)

    s = data["striker"]
    if "diameter_mm" not in s:
        raise err("missing striker.diameter_mm")
    striker = StrikerSpec(positive("striker", "diameter_mm", s["diameter_mm"]),
                          positive("striker", "velocity_m_s", s.get("velocity_m_s", _d.V0_M_S)))
    l = data.get("ldv", {})
    ldv = LDVSpec(angle_deg=float(l.get("angle_deg", _d.ANGLE_DEG)),
                  scale_m_s_per_V=positive("ldv", "scale_m_s_per_V", l.get("scale_m_s_per_V", _d.SCALE_M_S_PER_V)),
                  channel=l.get("channel", _d.LDV_CHANNEL), delay_s=float(l.get("delay_s", _d.DELAY_S)))
    if not 0.0 <= ldv.angle_deg < 90.0:
        raise err(f"ldv.angle_deg = {ldv.angle_deg!r}: expected 0 <= angle < 90 degrees")
    tr = data.get("trigger", {})
    trig = TriggerSpec(channel=tr.get("channel", _d.TRIGGER_CHANNEL), polarity=tr.get("polarity", _d.TRIGGER_POLARITY))
    if trig.polarity not in (1, -1):
        raise err(f"trigger.polarity = {trig.polarity!r}: expected 1 or -1")
    if str(ldv.channel) == str(trig.channel):
        raise err(f"ldv.channel and trigger.channel are both {str(ldv.channel)!r}: the LDV and the trigger (sensor bead) "
                  f"must be two different channels")
    checks = {}
    for k, v in data.get("checks", {}).items():
        checks[k] = positive("checks", k, v)
    if "min_ok" in checks and not checks["min_ok"] <= 1:
        raise err(f"checks.min_ok = {checks['min_ok']!r}: expected a fraction in (0, 1]")
    run = {k: (v if isinstance(v, str) else str(v)) for k, v in data.get("run", {}).items()}
    return Experiment(chain, striker, ldv, trig, source=None if path is None else str(path), extra=extra,
                      checks=checks, run=run)
