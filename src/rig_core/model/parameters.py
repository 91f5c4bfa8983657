"""Loading and validating the rig parameter file (``config/rig_parameters.yaml``).

Each entry holds ``value`` (model scale) or ``full_scale`` + ``quantity`` (converted with the
paper's Table 1 similitude, see :mod:`rig_core.model.similitude`), a ``unit`` and a ``source``.
The allowed range of every key is fixed here, in :data:`SCHEMA`; a bad file fails with a
:class:`ParameterError` naming the key, the value and the allowed range.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Literal

import yaml

from rig_core.model.errors import ParameterError
from rig_core.model.similitude import quantity_from_name, to_model

Kind = Literal["float", "vec3", "int", "str"]


@dataclass(frozen=True, slots=True)
class Spec:
    """Allowed type and closed range of one parameter (SI, model scale)."""

    kind: Kind
    lo: float = 0.0
    hi: float = 0.0
    unit: str = ""


def _f(lo: float, hi: float, unit: str) -> Spec:
    return Spec("float", lo, hi, unit)


#: Every key of the file, with its allowed range (model-scale SI values).
SCHEMA: dict[str, Spec] = {
    "similitude_scale": _f(1.0, 100.0, "-"),
    "gravity": _f(9.7, 9.9, "m/s^2"),
    **{
        f"bodies.{b}.{k}": s
        for b in ("car_body", "bolster", "side_frame", "wheelset")
        for k, s in (
            ("mass", _f(0.1, 1.0e4, "kg")),
            ("cg_height", _f(0.0, 1.0, "m")),
            ("inertia", Spec("vec3", 1.0e-4, 1.0e4, "kg m^2")),
        )
    },
    "bodies.roller.spin_inertia": _f(1.0e-3, 100.0, "kg m^2"),
    "bodies.roller.bearing_damping": _f(0.0, 10.0, "N m s/rad"),
    "geometry.semi_wheelbase": _f(0.05, 1.0, "m"),
    "geometry.side_frame_semi_spacing": _f(0.05, 0.5, "m"),
    "geometry.secondary_height": _f(0.0, 0.5, "m"),
    "geometry.car_interface_height": _f(0.0, 0.5, "m"),
    "geometry.car_spring_semi_spacing": _f(0.0, 0.5, "m"),
    "geometry.wedge_longitudinal_offset": _f(0.0, 0.2, "m"),
    "primary.kx": _f(1.0e3, 1.0e8, "N/m"),
    "primary.ky": _f(1.0e3, 1.0e8, "N/m"),
    "primary.kz": _f(1.0e3, 1.0e8, "N/m"),
    "primary.k_roll": _f(0.0, 1.0e5, "N m/rad"),
    "primary.k_yaw": _f(0.0, 1.0e5, "N m/rad"),
    "primary.cx": _f(0.0, 1.0e5, "N s/m"),
    "primary.cy": _f(0.0, 1.0e5, "N s/m"),
    "primary.cz": _f(0.0, 1.0e5, "N s/m"),
    "primary.bumpstop_lateral_clearance": _f(0.0, 0.05, "m"),
    "primary.bumpstop_lateral_stiffness": _f(0.0, 1.0e7, "N/m"),
    "primary.bumpstop_vertical_clearance": _f(0.0, 0.05, "m"),
    "primary.bumpstop_vertical_stiffness": _f(0.0, 1.0e8, "N/m"),
    "secondary.kx": _f(1.0e2, 1.0e7, "N/m"),
    "secondary.ky": _f(1.0e2, 1.0e7, "N/m"),
    "secondary.kz": _f(1.0e2, 1.0e7, "N/m"),
    "secondary.cx": _f(0.0, 1.0e5, "N s/m"),
    "secondary.cy": _f(0.0, 1.0e5, "N s/m"),
    "secondary.cz": _f(0.0, 1.0e5, "N s/m"),
    "secondary.yaw_damping": _f(0.0, 1.0e4, "N m s/rad"),
    "secondary.wedge_control_stiffness": _f(0.0, 1.0e6, "N/m"),
    "secondary.wedge_angle": _f(0.1, 1.4, "rad"),
    "secondary.wedge_friction": _f(0.0, 1.0, "-"),
    "secondary.wedge_slip_velocity": _f(1.0e-4, 0.1, "m/s"),
    "secondary.wedge_equivalent_amplitude": _f(1.0e-5, 0.05, "m"),
    "secondary.wedge_equivalent_frequency": _f(0.1, 100.0, "Hz"),
    "secondary.bumpstop_lateral_clearance": _f(0.0, 0.05, "m"),
    "secondary.bumpstop_lateral_stiffness": _f(0.0, 1.0e7, "N/m"),
    "car_bolster.spring_kx": _f(1.0e2, 1.0e7, "N/m"),
    "car_bolster.spring_ky": _f(1.0e2, 1.0e7, "N/m"),
    "car_bolster.spring_kz": _f(1.0e2, 1.0e7, "N/m"),
    "car_bolster.anti_roll": _f(0.0, 1.0e6, "N m/rad"),
    "car_bolster.lateral_damping": _f(0.0, 1.0e5, "N s/m"),
    "car_bolster.vertical_damping": _f(0.0, 1.0e5, "N s/m"),
    "car_bolster.yaw_damping": _f(0.0, 1.0e4, "N m s/rad"),
    "car_bolster.bumpstop_lateral_clearance": _f(0.0, 0.05, "m"),
    "car_bolster.bumpstop_lateral_stiffness": _f(0.0, 1.0e7, "N/m"),
    "car_bolster.traction_kx": _f(1.0e2, 1.0e7, "N/m"),
    "car_bolster.traction_cx": _f(0.0, 1.0e5, "N s/m"),
    "drive.kp": _f(0.0, 1.0e4, "N m s/rad"),
    "drive.ki": _f(0.0, 1.0e6, "N m/rad"),
    "drive.torque_limit": _f(0.0, 1.0e4, "N m"),
    "brake.regularisation_speed": _f(1.0e-3, 10.0, "rad/s"),
    "contact.dry_set": Spec("str"),
    "contact.wet_set": Spec("str"),
    "integration.step_size": _f(1.0e-6, 1.0e-3, "s"),
    "integration.steps_per_frame": Spec("int", 1, 1000, "-"),
    "integration.jacobian_interval": Spec("int", 1, 1000, "frames"),
    "integration.timing_sample_interval": Spec("int", 1, 1_000_000, "frames"),
    "faults.max_penetration": _f(1.0e-5, 0.05, "m"),
    "faults.max_displacement": _f(1.0e-3, 0.5, "m"),
    "faults.max_rotation": _f(1.0e-3, 0.5, "rad"),
}

_ENTRY_KEYS = {"value", "full_scale", "quantity", "unit", "source"}


class _Loader(yaml.SafeLoader):
    """Safe loader that also reads ``1.0e5`` (YAML 1.2 floats) as numbers, not strings."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def safe_load(text: str) -> Any:
    """Parse YAML text with :class:`_Loader` (shared with the scenario loader)."""
    return yaml.load(text, Loader=_Loader)


@dataclass(frozen=True, slots=True)
class RigParameters:
    """Validated parameters, model scale, SI units.

    Attributes:
        values: key (dotted path) -> float, tuple of 3 floats, int or str.
        sources: key -> source text of the value.
        path: file the parameters came from.
    """

    values: Mapping[str, Any]
    sources: Mapping[str, str]
    path: str

    def f(self, key: str) -> float:
        """A scalar parameter [SI]."""
        return float(self.values[key])

    def vec3(self, key: str) -> tuple[float, float, float]:
        """A 3-vector parameter [SI]."""
        v = self.values[key]
        return (float(v[0]), float(v[1]), float(v[2]))

    def i(self, key: str) -> int:
        """An integer parameter."""
        return int(self.values[key])

    def s(self, key: str) -> str:
        """A string parameter."""
        return str(self.values[key])

    def replace(self, **changes: Any) -> RigParameters:
        """A copy with some values changed (keys with dots written as ``__``), re-validated.

        Example: ``params.replace(primary__kz=2e6)``.
        """
        values = dict(self.values)
        for k, v in changes.items():
            key = k.replace("__", ".")
            if key not in SCHEMA:
                raise ParameterError(f"unknown parameter key {key!r}")
            values[key] = _check(key, v, SCHEMA[key])
        return RigParameters(values=values, sources=self.sources, path=self.path)


def _range_text(spec: Spec) -> str:
    return f"[{spec.lo:g}, {spec.hi:g}] {spec.unit}"


def _check(key: str, value: Any, spec: Spec) -> Any:
    if spec.kind == "str":
        if not isinstance(value, str) or not value:
            raise ParameterError(f"{key} = {value!r}: must be a non-empty string")
        return value
    if spec.kind == "vec3":
        if not isinstance(value, list | tuple) or len(value) != 3:
            raise ParameterError(f"{key} = {value!r}: must be a list of 3 numbers")
        return tuple(_check_scalar(key, v, spec) for v in value)
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(f"{key} = {value!r}: must be an integer in {_range_text(spec)}")
        if not spec.lo <= value <= spec.hi:
            raise ParameterError(f"{key} = {value!r} outside the allowed range {_range_text(spec)}")
        return value
    return _check_scalar(key, value, spec)


def _check_scalar(key: str, value: Any, spec: Spec) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(f"{key} = {value!r}: must be a number in {_range_text(spec)}")
    v = float(value)
    if not spec.lo <= v <= spec.hi:  # also rejects NaN
        raise ParameterError(f"{key} = {value!r} outside the allowed range {_range_text(spec)}")
    return v


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping) and not (_ENTRY_KEYS & set(v)):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def default_parameter_path() -> Path:
    """Path of the packaged default parameter file."""
    return Path(str(resources.files("rig_core") / "config" / "rig_parameters.yaml"))


def parse_parameters(tree: Mapping[str, Any], *, path: str = "<memory>") -> RigParameters:
    """Validate a parsed parameter tree (as loaded from YAML) and convert it to model scale.

    Raises:
        ParameterError: naming the key, the value and the allowed range.
    """
    flat = _flatten({k: v for k, v in tree.items() if k != "schema_version"})
    unknown = sorted(set(flat) - set(SCHEMA))
    if unknown:
        raise ParameterError(f"{path}: unknown parameter key(s): {', '.join(unknown)}")
    missing = sorted(set(SCHEMA) - set(flat))
    if missing:
        raise ParameterError(f"{path}: missing parameter key(s): {', '.join(missing)}")
    scale_entry = flat["similitude_scale"]
    scale = _check(
        "similitude_scale",
        _entry_value("similitude_scale", scale_entry, 4.0),
        SCHEMA["similitude_scale"],
    )
    values: dict[str, Any] = {}
    sources: dict[str, str] = {}
    for key, entry in flat.items():
        raw = _entry_value(key, entry, scale)
        values[key] = _check(key, raw, SCHEMA[key])
        sources[key] = str(entry["source"])
    return RigParameters(values=values, sources=sources, path=path)


def _entry_value(key: str, entry: Any, scale: float) -> Any:
    if not isinstance(entry, Mapping):
        raise ParameterError(
            f"{key} = {entry!r}: must be a mapping with value/full_scale, unit, source"
        )
    extra = set(entry) - _ENTRY_KEYS
    if extra:
        raise ParameterError(
            f"{key}: unknown field(s) {sorted(extra)}; allowed {sorted(_ENTRY_KEYS)}"
        )
    if not str(entry.get("source", "")).strip():
        raise ParameterError(f"{key}: every value needs a non-empty 'source'")
    if ("value" in entry) == ("full_scale" in entry):
        raise ParameterError(f"{key}: give exactly one of 'value' or 'full_scale'")
    if "value" in entry:
        return entry["value"]
    if "quantity" not in entry:
        raise ParameterError(f"{key}: 'full_scale' needs a 'quantity' (similitude row)")
    q = quantity_from_name(str(entry["quantity"]))
    fs = entry["full_scale"]
    if isinstance(fs, list):
        return [to_model(float(v), q, scale=scale) for v in fs]
    if isinstance(fs, bool) or not isinstance(fs, int | float):
        raise ParameterError(f"{key}: full_scale = {fs!r} must be a number")
    return to_model(float(fs), q, scale=scale)


def load_parameters(path: str | Path | None = None) -> RigParameters:
    """Load and validate a parameter file (default: the packaged ``rig_parameters.yaml``).

    Raises:
        ParameterError: for a missing file, bad YAML, or any invalid entry.
    """
    p = Path(path) if path is not None else default_parameter_path()
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {p}: {exc}") from exc
    try:
        tree = safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"{p}: invalid YAML: {exc}") from exc
    if not isinstance(tree, Mapping):
        raise ParameterError(f"{p}: top level must be a mapping")
    return parse_parameters(tree, path=str(p))
