"""The simulator's plant files: the detection vehicle file plus what only a simulator needs.

A plant file is YAML and *extends* the detection vehicle file of :mod:`rudder_fd.vehicle`:
its ``hull``, ``fins``, ``servo``, ``sensors`` and ``autopilot`` sections hold the detection
keys plus the plant's own (buoyancy, inertia, fin drag and servo dynamics, the servo current
model, sensor noise, autopilot gains), and ``added_mass``, ``damping`` and ``propeller`` are
the plant's alone. :func:`load_vehicle` reads both parts of one file: the detection part
through :func:`rudder_fd.vehicle.vehicle_from_dict` (``Vehicle.detection``), the rest here.
The detection chain never imports this module. Every key carries its unit and the file
cites where each number comes from. Hydrodynamic coefficients use SNAME names (``X_udot``, ``M_qq`` for
``M_{q|q|}``, ``Y_uv`` ...) in the sign convention of Fossen (2011) and Prestero (2001):
the force or moment *on* the vehicle is the coefficient times its term.

Two presets ship in ``rudder_fd/data/vehicles``: ``sailfish210`` (the paper's Table 2,
other coefficients scaled from REMUS, see :func:`scale_from_remus`) and ``remus100``
(Prestero 2001).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from rudder_fd.errors import VehicleError
from rudder_fd.fins import FINS, LAYOUT_OFFSET_DEG, fin_geometry
from rudder_fd.vehicle import G, PRESET_DIR, DetectionVehicle, preset_names, read_yaml
from rudder_fd.vehicle import vehicle_from_dict as detection_from_dict

VEHICLE_DIR = PRESET_DIR


@dataclass(frozen=True)
class Hull:
    """Rigid-body properties; origin at the centre of buoyancy, SNAME body axes."""

    mass_kg: float
    buoyancy_n: float          # B = rho g volume (N)
    length_m: float
    diameter_m: float
    rho_kgm3: float            # water density (kg/m^3)
    cg_m: tuple[float, float, float]   # centre of gravity relative to the CB (m)
    inertia_kgm2: tuple[float, float, float]  # Ixx, Iyy, Izz about the CG axes (kg m^2)

    @property
    def weight_n(self) -> float:
        return self.mass_kg * G


@dataclass(frozen=True)
class AddedMass:
    """Added-mass derivatives (kg, kg m, kg m^2), Fossen sign (negative on the diagonal)."""

    X_udot: float
    Y_vdot: float
    Z_wdot: float
    K_pdot: float
    M_qdot: float
    N_rdot: float
    Y_rdot: float = 0.0
    Z_qdot: float = 0.0
    M_wdot: float = 0.0
    N_vdot: float = 0.0


@dataclass(frozen=True)
class Damping:
    """Quadratic (X_uu = X_{u|u|}, kg/m ...) and linear (X_u, kg/s ...) damping, body lift."""

    X_uu: float
    Y_vv: float
    Z_ww: float
    K_pp: float
    M_qq: float
    N_rr: float
    Y_rr: float = 0.0
    Z_qq: float = 0.0
    M_ww: float = 0.0
    N_vv: float = 0.0
    Y_uv: float = 0.0      # body lift force (kg/m)
    Z_uw: float = 0.0
    M_uw: float = 0.0      # body lift moment (kg); the Munk moment comes from the added mass
    N_uv: float = 0.0
    X_u: float = 0.0       # linear damping, keeps the plant well behaved at low speed
    Y_v: float = 0.0
    Z_w: float = 0.0
    K_p: float = 0.0
    M_q: float = 0.0
    N_r: float = 0.0


@dataclass(frozen=True)
class Fins:
    """Four independent fins; each makes its own lift from its local angle of attack."""

    layout: str                 # 'cross' or 'x'
    x_m: float                  # axial position of the fins' centre of pressure (m, < 0 aft)
    radius_m: float             # radial distance of a fin's centre of pressure from the x axis (m)
    area_m2: float              # planform area of one fin (m^2)
    lift_slope_per_rad: float   # dC_L/d alpha of one fin (1/rad)
    stall_deg: float            # C_L = slope * a_s * tanh(alpha / a_s): soft stall scale (deg)
    drag_cd0: float             # zero-lift drag coefficient of one fin
    drag_k: float               # induced drag factor, C_D = cd0 + k C_L^2
    hinge_arm_m: float          # centre of pressure aft of the hinge axis (m): hinge moment = lift * arm
    max_deg: float              # fin angle limit (deg), Eq. 8 of the paper
    servo_time_constant_s: float
    servo_rate_deg_s: float     # servo slew-rate limit (deg/s)

    def geometry(self) -> tuple[np.ndarray, np.ndarray]:
        """Fin centre-of-pressure positions and + trailing-edge directions, (4, 3) each."""
        rs, ts = zip(*(fin_geometry(f, self.layout, self.x_m, self.radius_m) for f in FINS))
        return np.array(rs), np.array(ts)


@dataclass(frozen=True)
class Propeller:
    """Open-water propeller: T = rho D^4 K_T n|n|, Q = rho D^5 K_Q n|n| (Eq. 6), K = K0 - K_J J."""

    diameter_m: float
    kt0: float
    kt_j: float
    kq0: float
    kq_j: float
    wake_fraction: float        # inflow speed u_a = (1 - w) u
    time_constant_s: float      # shaft speed lag (s)
    n_max_rps: float            # shaft speed limit (rev/s)


@dataclass(frozen=True)
class ServoCurrent:
    """Fin servo current model (A), the plant file's ``servo`` section."""

    idle_a: float               # electronics, fin at rest and unloaded
    load_a_per_nm: float        # motor current per N m of hinge moment
    speed_a_per_rad_s: float    # friction / back-EMF current per rad/s of servo speed
    start_a: float              # start transient when the servo accelerates from rest to full rate
    start_time_constant_s: float
    stall_current_a: float      # locked-rotor (stall) current
    stall_error_deg: float      # position error at which a blocked servo reaches stall current
    deadband_deg: float         # servo position deadband


@dataclass(frozen=True)
class Sensors:
    """Noise (1 sigma), bias (1 sigma of a constant drawn per run) and datasheet accuracies."""

    ahrs_attitude_noise_deg: float
    ahrs_heading_noise_deg: float
    ahrs_attitude_bias_deg: float
    ahrs_heading_bias_deg: float
    ahrs_gyro_noise_deg_s: float
    ahrs_gyro_bias_deg_s: float
    ahrs_accel_noise_mps2: float
    ahrs_accel_bias_mps2: float
    dvl_noise_fraction: float   # sigma as a fraction of speed
    dvl_noise_floor_mps: float
    dvl_dropout_start_prob: float   # per DVL sample, probability a dropout starts
    dvl_dropout_mean_s: float
    propeller_noise_rps: float
    current_noise_a: float
    depth_noise_m: float        # the autopilot's depth sensor
    accuracy_attitude_deg: float     # datasheet accuracies: the kappa of Eq. 14-16
    accuracy_heading_deg: float
    accuracy_gyro_deg_s: float
    accuracy_accel_mps2: float
    accuracy_dvl_fraction: float
    accuracy_propeller_fraction: float


@dataclass(frozen=True)
class Autopilot:
    """Gains of the depth / pitch / heading / speed / roll loops (SI, rad).

    The roll loop (``roll_kp``, ``roll_kd_s``: a PD law adding differential fin commands)
    runs only when ``controls_roll`` is true; the scenario can switch it (``roll_control``).
    """

    depth_kp_rad_per_m: float
    depth_ki_rad_per_ms: float
    pitch_max_deg: float
    pitch_kp: float
    pitch_kd_s: float
    heading_kp: float
    heading_ki_per_s: float
    heading_kd_s: float
    roll_kp: float
    roll_kd_s: float
    speed_kp_rps_per_mps: float
    speed_ki_rps_per_m: float
    los_lookahead_m: float
    controls_roll: bool = False


@dataclass(frozen=True)
class Vehicle:
    """A whole plant file; ``detection`` is its detection part (what the chain may know)."""

    name: str
    description: str
    source: str
    hull: Hull
    added_mass: AddedMass
    damping: Damping
    fins: Fins
    propeller: Propeller
    servo: ServoCurrent
    sensors: Sensors
    autopilot: Autopilot
    detection: DetectionVehicle

    def mass_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Rigid-body and added-mass matrices M_RB, M_A (6x6), origin at the CB (Fossen 3.44, 6.36)."""
        h, a = self.hull, self.added_mass
        m = h.mass_kg
        rg = np.array(h.cg_m)
        s = _skew(rg)
        i_cg = np.diag(h.inertia_kgm2)
        m_rb = np.zeros((6, 6))
        m_rb[:3, :3] = m * np.eye(3)
        m_rb[:3, 3:] = -m * s
        m_rb[3:, :3] = m * s
        m_rb[3:, 3:] = i_cg - m * s @ s
        m_a = -np.diag([a.X_udot, a.Y_vdot, a.Z_wdot, a.K_pdot, a.M_qdot, a.N_rdot])
        m_a[1, 5] = m_a[5, 1] = -0.5 * (a.Y_rdot + a.N_vdot)
        m_a[2, 4] = m_a[4, 2] = -0.5 * (a.Z_qdot + a.M_wdot)
        return m_rb, m_a

    def fin_lift_coefficient(self) -> float:
        """1/2 rho S C_L_alpha of one fin (kg/m): its lift per (m/s)^2 per rad."""
        return 0.5 * self.hull.rho_kgm3 * self.fins.area_m2 * self.fins.lift_slope_per_rad

    def with_roll_control(self, on: bool) -> Vehicle:
        """The same vehicle with its autopilot's roll loop switched on or off (plant and detection part)."""
        if on == self.autopilot.controls_roll:
            return self
        return dataclasses.replace(self, autopilot=dataclasses.replace(self.autopilot, controls_roll=on),
                                   detection=dataclasses.replace(self.detection, controls_roll=on))


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


_SECTIONS: dict[str, type] = {
    'hull': Hull, 'added_mass': AddedMass, 'damping': Damping, 'fins': Fins,
    'propeller': Propeller, 'servo': ServoCurrent, 'sensors': Sensors,
    'autopilot': Autopilot,
}
_POSITIVE = {
    'hull': ('mass_kg', 'buoyancy_n', 'length_m', 'diameter_m', 'rho_kgm3'),
    'fins': ('area_m2', 'lift_slope_per_rad', 'stall_deg', 'max_deg', 'servo_time_constant_s',
             'servo_rate_deg_s', 'radius_m'),
    'propeller': ('diameter_m', 'time_constant_s', 'n_max_rps', 'kt0', 'kq0'),
    'servo': ('stall_current_a', 'start_time_constant_s', 'stall_error_deg'),
}


def vehicle_names() -> list[str]:
    """Names of the shipped vehicle presets."""
    return preset_names()


def load_vehicle(name_or_path: str | Path) -> Vehicle:
    """Load a preset by name (``sailfish210``, ``remus100``) or a plant YAML by path.

    Raises
    ------
    VehicleError
        one line naming the file and the field that is missing, malformed or out of range.
    """
    text = str(name_or_path)
    path = Path(text)
    if path.suffix not in ('.yaml', '.yml'):
        if text not in vehicle_names():
            raise VehicleError(
                f'unknown vehicle {text!r}; presets are {", ".join(vehicle_names())} '
                'or give the path of a vehicle .yaml')
        path = VEHICLE_DIR / f'{text}.yaml'
    if not path.is_file():
        raise VehicleError(f'vehicle file {text!r} does not exist')
    return vehicle_from_dict(read_yaml(path), path.name)


def vehicle_from_dict(data: Any, source: str) -> Vehicle:
    """Build and validate a :class:`Vehicle` from parsed YAML (see :func:`load_vehicle`)."""
    def fail(field: str, why: str) -> VehicleError:
        return VehicleError(f'vehicle {source!r}: {field}: {why}')

    if not isinstance(data, dict):
        raise VehicleError(f'vehicle {source!r}: the file must be a mapping of sections')
    # the detection part first: it reports every key that neither part knows
    own = {section: (frozenset(f.name for f in fields(cls)) if section in ('hull', 'fins', 'servo',
                                                                          'sensors', 'autopilot') else '*')
           for section, cls in _SECTIONS.items()}
    detection = detection_from_dict(data, source, extra=own)
    parts: dict[str, Any] = {}
    for section, cls in _SECTIONS.items():
        raw = data.get(section)
        if not isinstance(raw, dict):
            raise fail(section, 'missing section (a mapping)')
        names = {f.name: f for f in fields(cls)}
        if own[section] == '*':          # the plant's alone: nobody else reports its unknown keys
            for key in raw:
                if key not in names:
                    raise fail(f'{section}.{key}', f'unknown key; known keys are {", ".join(names)}')
        values: dict[str, Any] = {}
        for name, f in names.items():
            if name not in raw:
                if f.default is dataclasses.MISSING:
                    raise fail(f'{section}.{name}', 'missing')
                continue
            values[name] = _check_value(raw[name], f.type, lambda why, n=name: fail(f'{section}.{n}', why))
        for name in _POSITIVE.get(section, ()):
            if name in values and values[name] <= 0:
                raise fail(f'{section}.{name}', f'must be > 0, got {values[name]}')
        parts[section] = cls(**values)
    fins = parts['fins']
    if fins.layout not in LAYOUT_OFFSET_DEG:
        raise fail('fins.layout', f'must be one of {", ".join(LAYOUT_OFFSET_DEG)}, got {fins.layout!r}')
    if fins.x_m >= 0:
        raise fail('fins.x_m', f'fins must sit aft of the centre of buoyancy (x < 0), got {fins.x_m}')
    if not 0 < fins.max_deg <= 60:
        raise fail('fins.max_deg', f'must be in (0, 60], got {fins.max_deg}')
    hull = parts['hull']
    if abs(hull.buoyancy_n / hull.weight_n - 1) > 0.2:
        raise fail('hull.buoyancy_n', f'{hull.buoyancy_n} N is more than 20 % away from the weight '
                   f'{hull.weight_n:.1f} N')
    if any(i <= 0 for i in hull.inertia_kgm2):
        raise fail('hull.inertia_kgm2', 'moments of inertia must be > 0')
    if detection.fins.area_m2 is None:
        raise fail('fins.area_m2', 'missing: the plant needs the fin area and lift slope')
    return Vehicle(name=detection.name, description=detection.description, source=detection.source,
                   detection=detection, **parts)


def _check_value(value: Any, annotation: str, fail) -> Any:
    if annotation == 'bool':
        if not isinstance(value, bool):
            raise fail(f'must be true or false, got {value!r}')
        return value
    if annotation == 'str':
        if not isinstance(value, str):
            raise fail(f'must be a string, got {value!r}')
        return value
    if annotation.startswith('tuple'):
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise fail(f'must be a list of 3 numbers, got {value!r}')
        return tuple(_number(v, fail) for v in value)
    return _number(value, fail)


def _number(value: Any, fail) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise fail(f'must be a number, got {value!r}')
    if not math.isfinite(value):
        raise fail(f'must be finite, got {value!r}')
    return float(value)


# Slender-body proportionality used to carry REMUS 100's coefficients to another hull:
# each coefficient scales as rho * d^a * L^b (Prestero 2001 derives them the same way:
# added mass ~ rho pi r^2 L, cross-flow drag ~ rho d L, lift ~ rho d^2, arms ~ L).
SCALING_EXPONENTS: dict[str, tuple[int, int]] = {
    'X_udot': (2, 1), 'Y_vdot': (2, 1), 'Z_wdot': (2, 1), 'K_pdot': (4, 1),
    'M_qdot': (2, 3), 'N_rdot': (2, 3), 'Y_rdot': (2, 2), 'Z_qdot': (2, 2),
    'M_wdot': (2, 2), 'N_vdot': (2, 2),
    'X_uu': (1, 1), 'Y_vv': (1, 1), 'Z_ww': (1, 1), 'K_pp': (4, 1),
    'M_qq': (1, 4), 'N_rr': (1, 4), 'Y_rr': (1, 3), 'Z_qq': (1, 3), 'M_ww': (1, 2), 'N_vv': (1, 2),
    'Y_uv': (2, 0), 'Z_uw': (2, 0), 'M_uw': (2, 1), 'N_uv': (2, 1),
    'X_u': (1, 1), 'Y_v': (1, 1), 'Z_w': (1, 1), 'K_p': (4, 0), 'M_q': (1, 3), 'N_r': (1, 3),
}


def scale_from_remus(remus: Vehicle, length_m: float, diameter_m: float, rho_kgm3: float) -> dict[str, float]:
    """REMUS 100 coefficients carried to a hull of another length, diameter and water density.

    Returns a mapping coefficient name -> value for the added-mass and damping sections,
    ``c = c_remus * (rho / rho_r) * (d / d_r)^a * (L / L_r)^b`` with (a, b) from
    :data:`SCALING_EXPONENTS`.
    """
    h = remus.hull
    out: dict[str, float] = {}
    for section in (remus.added_mass, remus.damping):
        for f in fields(section):
            a, b = SCALING_EXPONENTS[f.name]
            scale = (rho_kgm3 / h.rho_kgm3) * (diameter_m / h.diameter_m) ** a * (length_m / h.length_m) ** b
            out[f.name] = getattr(section, f.name) * scale
    return out
