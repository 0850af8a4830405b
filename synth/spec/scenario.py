"""Time-domain scenarios: what the hand intends, what it is, what the slave touches (docs/problem-format.md).

A scenario (in the problem under ``scenarios:``, or a mapping passed to :func:`synth.simulate`)::

    name: rubber-band
    duration_s: 6
    operator: {motion: sine, amplitude: 0.02, frequency_hz: 0.5}   # intended hand motion x_d (m)
    hand: {mass: 0.1, damping: 5, stiffness: 500}                   # passive hand tracking it
    environment: {stiffness: 300, damping: 2}                       # or: none
    nonideal: {friction: true, quantization: true, sampling: true}  # all false = the linear model

The hand is a passive impedance between ``x_d`` and the master; the force it applies is

.. math::

    f_h = k_h (x_d - x_m) + b_h (\\dot x_d - \\dot x_m) - m_h \\ddot x_m .

Motions (``operator.motion``): ``sine`` (``offset + amplitude·sin(2π f t + phase)``, optionally
faded in over ``ramp_in_s``), ``ramp``
(from ``offset`` to ``offset + amplitude`` in ``ramp_s`` starting at ``start_s``), ``steps``
(through ``levels`` every ``period_s``, each change a ramp of ``rise_s``), ``file`` (a CSV or
``.npy`` of two columns ``t, x_d``, at most 1 MiB, linearly interpolated and held at its ends) and ``hold``
(``x_d = offset``).

Environments (``environment``): ``none``; a linear ``{stiffness, damping, mass, position}``
(``f_e = m_e ẍ_s + b_e ẋ_s + k_e (x_s - position)``); ``{type: contact, position, stiffness,
damping}`` (a wall occupying ``x_s > position``); ``{type: rubber_band, anchor, slack, stiffness,
damping}`` (pulls toward ``anchor`` only when ``|x_s - anchor| > slack``).

Every field is checked by the pydantic models below (unknown keys are errors); a failure is one
:class:`~synth.errors.InputError` sentence such as ``scenarios.0.hand.damping: must be >= 0,
got -1``.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field, PrivateAttr, ValidationError

from synth import files
from synth.errors import InputError
from synth.spec.fields import Finite, NonNeg, PlainName, Positive, StrictModel, error_sentence, format_value

__all__ = ["BUILTIN", "ENVIRONMENT_TYPES", "EXPERIMENTS", "MOTIONS", "Contact", "File", "Hand", "Hold", "Initial",
           "Nonideal", "Ramp", "RubberBand", "ScenarioSpec", "Sine", "Spring", "Steps", "builtin", "intended_motion",
           "load_trajectory", "parse_scenario"]

MOTIONS = ("sine", "ramp", "steps", "file", "hold")
ENVIRONMENT_TYPES = ("spring", "contact", "rubber_band")


# --------------------------------------------------------------------------------------------
# operator motions


class Sine(StrictModel):
    """``x_d = offset + amplitude·sin(2π·frequency_hz·t + phase_rad)`` (m).

    ``ramp_in_s`` > 0 fades the amplitude in with a smooth step over that time (no start-up jolt).
    """

    motion: Literal["sine"] = "sine"
    amplitude: Finite = 0.02
    frequency_hz: Positive = 0.5
    offset: Finite = 0.0
    phase_rad: Finite = 0.0
    ramp_in_s: NonNeg = 0.0


class Ramp(StrictModel):
    """From ``offset`` to ``offset + amplitude`` (m) in ``ramp_s`` seconds from ``start_s``."""

    motion: Literal["ramp"] = "ramp"
    amplitude: Finite = 0.02
    ramp_s: Positive = 1.0
    start_s: NonNeg = 0.0
    offset: Finite = 0.0


class Steps(StrictModel):
    """Through ``levels`` (m) every ``period_s``, each change a linear ramp of ``rise_s``."""

    motion: Literal["steps"] = "steps"
    levels: Annotated[list[Finite], Field(min_length=1)] = [0.0, 0.01, 0.0, -0.01]
    period_s: Positive = 1.0
    rise_s: NonNeg = 0.01
    offset: Finite = 0.0


class File(StrictModel):
    """A recorded trajectory: CSV (``t, x_d`` columns, optional header) or ``.npy`` of shape (n, 2)."""

    motion: Literal["file"] = "file"
    path: str
    scale: Finite = 1.0
    offset: Finite = 0.0


class Hold(StrictModel):
    """``x_d = offset`` (a hand holding still)."""

    motion: Literal["hold"] = "hold"
    offset: Finite = 0.0


_MOTION_MODELS: dict[str, type[StrictModel]] = {"sine": Sine, "ramp": Ramp, "steps": Steps, "file": File, "hold": Hold}


class Hand(StrictModel):
    """The operator's hand: mass (kg), damping (N·s/m), stiffness (N/m), all >= 0."""

    mass: NonNeg = 0.1
    damping: NonNeg = 5.0
    stiffness: NonNeg = 500.0


# --------------------------------------------------------------------------------------------
# environments


class Spring(StrictModel):
    """Linear environment ``f_e = mass·ẍ_s + damping·ẋ_s + stiffness·(x_s - position)``."""

    type: Literal["spring"] = "spring"
    stiffness: NonNeg
    damping: NonNeg = 0.0
    mass: NonNeg = 0.0
    position: Finite = 0.0
    name: str | None = None
    weight: Positive = 1.0


class Contact(StrictModel):
    """A unilateral wall occupying ``x_s > position``: ``f_e = k (x_s - position) + b ẋ_s`` inside.

    A linear (Kelvin–Voigt) contact: its damper may pull briefly while the slave leaves the wall.
    """

    type: Literal["contact"]
    position: Finite = 0.0
    stiffness: Positive
    damping: NonNeg = 0.0


class RubberBand(StrictModel):
    """A band tied at ``anchor``: it pulls only when stretched beyond ``slack`` (m), either way."""

    type: Literal["rubber_band"]
    anchor: Finite = 0.0
    slack: NonNeg = 0.0
    stiffness: Positive
    damping: NonNeg = 0.0


_ENV_MODELS: dict[str, type[StrictModel]] = {"spring": Spring, "contact": Contact, "rubber_band": RubberBand}


class Nonideal(StrictModel):
    """Switchable non-idealities; all false is exactly the linear model of docs/theory.md §1.

    ``friction``: Dahl friction in both arms and the controller's Dahl compensator;
    ``quantization``: the controller reads encoder positions rounded to ``encoder_resolution``;
    ``sampling``: the controller runs at ``controller.rate_hz`` with a zero-order hold and the
    discrete estimators of :mod:`synth.model.controller` (a continuous controller when false, or when the
    problem has no ``rate_hz``).
    """

    friction: bool = True
    quantization: bool = True
    sampling: bool = True


class Initial(StrictModel):
    """Initial state: positions (m) and velocities (m/s) of master and slave."""

    x_m: Finite = 0.0
    x_s: Finite = 0.0
    v_m: Finite = 0.0
    v_s: Finite = 0.0


class ScenarioSpec(StrictModel):
    """A validated scenario, ready to simulate.

    Attributes
    ----------
    name : str
    duration_s : float
        Simulated time, s (at most 600).
    operator : Sine | Ramp | Steps | File | Hold
    hand : Hand
    environment : Spring | Contact | RubberBand | None
        None is free space.
    nonideal : Nonideal
    compensation : bool
        False zeroes the four feed-forward gains and the friction compensator (the paper's
        "without compensation"); k, w0 and b_c stay.
    initial : Initial
    substeps : int or None
        Plant steps per control period (default: chosen from the stiffest element).
    """

    name: PlainName
    duration_s: Annotated[float, Field(strict=True, allow_inf_nan=False, gt=0, le=600)] = 5.0
    operator: Sine | Ramp | Steps | File | Hold = Sine()
    hand: Hand = Hand()
    environment: Spring | Contact | RubberBand | None = None
    nonideal: Nonideal = Nonideal()
    compensation: bool = True
    initial: Initial = Initial()
    substeps: Annotated[int, Field(strict=True, ge=1, le=100)] | None = None
    description: str | None = None
    _where: str = PrivateAttr("scenario")

    @property
    def where(self) -> str:
        """Dotted location of the scenario in its file (``"scenarios.0"``), for error sentences."""
        return self._where


_TOP_KEYS = set(ScenarioSpec.model_fields)


# --------------------------------------------------------------------------------------------
# built-in scenarios: the paper's two experiments (docs/problem-format.md)

BUILTIN: dict[str, dict[str, Any]] = {
    "rubber-band": {
        "name": "rubber-band", "duration_s": 6.0,
        "description": "stretching an elastic band for several cycles (the paper's Fig. 4)",
        "operator": {"motion": "sine", "amplitude": 0.02, "frequency_hz": 0.5},
        "hand": {"mass": 0.1, "damping": 5.0, "stiffness": 500.0},
        "environment": {"stiffness": 300.0, "damping": 2.0},
        "nonideal": {"friction": True, "quantization": True, "sampling": True},
    },
    "free-space": {
        "name": "free-space", "duration_s": 4.0,
        "description": "moving the slave in free space (the paper's Fig. 5)",
        "operator": {"motion": "sine", "amplitude": 0.03, "frequency_hz": 1.0},
        "hand": {"mass": 0.1, "damping": 5.0, "stiffness": 500.0},
        "environment": "none",
        "nonideal": {"friction": True, "quantization": True, "sampling": True},
    },
}
EXPERIMENTS = ("rubber-band", "free-space")


def parse_scenario(data: Any, where: str = "scenario", base_dir: Path | None = None) -> ScenarioSpec:
    """Validate one scenario mapping.

    Parameters
    ----------
    data : mapping
        The scenario as written in YAML.
    where : str
        Dotted location used in error sentences, e.g. ``"scenarios.0"``.
    base_dir : Path, optional
        Folder that relative ``operator.path`` entries are resolved against.

    Raises
    ------
    InputError
        One sentence naming the field, e.g. ``scenarios.0.hand.damping: must be >= 0, got -1``.
    """
    if hasattr(data, "model_dump"):
        data = data.model_dump(exclude_none=True)
    if not isinstance(data, dict):
        raise InputError(f"{where}: must be a mapping with name, duration_s, operator, hand, environment, nonideal, "
                         f"got {type(data).__name__}")
    data = dict(data)
    for key in data:
        if key not in _TOP_KEYS:
            raise InputError(f"{where}.{key}: unknown key in {where} (allowed: {', '.join(sorted(_TOP_KEYS))})")
    if "name" not in data:
        raise InputError(f"{where}.name: required")
    op = data.get("operator")
    if op is not None:
        if not isinstance(op, dict):
            raise InputError(f"{where}.operator: must be a mapping with motion ({', '.join(MOTIONS)}), got {format_value(op)}")
        motion = op.get("motion", "sine")
        if motion not in _MOTION_MODELS:
            raise InputError(f"{where}.operator.motion: must be one of {', '.join(MOTIONS)}, got {format_value(motion)}")
        data["operator"] = _validate(_MOTION_MODELS[motion], op, f"{where}.operator")
    env = data.get("environment")
    if env is None or (isinstance(env, str) and env.strip().lower() in ("none", "free", "free space", "free-space")):
        data["environment"] = None
    elif isinstance(env, dict):
        kind = env.get("type", "spring")
        if kind not in _ENV_MODELS:
            raise InputError(f"{where}.environment.type: must be one of {', '.join(ENVIRONMENT_TYPES)}, got {format_value(kind)}")
        data["environment"] = _validate(_ENV_MODELS[kind], env, f"{where}.environment")
    else:
        raise InputError(f"{where}.environment: must be none or a mapping {{stiffness, damping, mass?}} "
                         f"(or type: contact / rubber_band), got {format_value(env)}")
    for key, model in (("hand", Hand), ("nonideal", Nonideal), ("initial", Initial)):
        if key in data:
            if not isinstance(data[key], dict):
                raise InputError(f"{where}.{key}: must be a mapping, got {format_value(data[key])}")
            data[key] = _validate(model, data[key], f"{where}.{key}")
    spec = _validate(ScenarioSpec, data, where)
    if isinstance(spec.operator, File):
        path = Path(spec.operator.path)
        if not path.is_absolute() and base_dir is not None and not path.exists():
            path = base_dir / path
        spec = spec.model_copy(update={"operator": spec.operator.model_copy(update={"path": str(path)})})
        load_trajectory(spec.operator, f"{where}.operator.path")  # fail early on a bad file
    spec._where = where
    return spec


def builtin(name: str) -> ScenarioSpec:
    """One of the built-in scenarios (``rubber-band``, ``free-space``).

    Parameters
    ----------
    name : str
        A key of :data:`BUILTIN`.

    Returns
    -------
    ScenarioSpec
    """
    return parse_scenario(BUILTIN[name], f"built-in scenario {name}")


# --------------------------------------------------------------------------------------------
# recorded trajectory files


def load_trajectory(op: File, where: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(t, x_d)`` of a recorded trajectory file, times strictly increasing.

    Parameters
    ----------
    op : File
        The ``file`` motion (its ``path`` already resolved).
    where : str
        Dotted location for error sentences (``"scenarios.0.operator.path"``).

    Returns
    -------
    (ndarray, ndarray), each shape (n,)
        Times in s and positions in m (before ``scale`` and ``offset``).

    Raises
    ------
    InputError
        A missing or unreadable file, not a regular file (``/dev/zero``, a FIFO), larger than
        :data:`synth.files.MAX_INPUT_BYTES`, a wrong shape, non-finite values or unordered times.
    """
    path = Path(op.path)
    what = "a trajectory file (CSV of t, x_d, or .npy of shape (n, 2))"
    if not path.exists():
        raise InputError(f"{where}: no such trajectory file {op.path!r}")
    try:  # the one bounded reader: a regular file of at most files.MAX_INPUT_BYTES, checked before reading
        data = files.read_bytes_file(path, what, "no such trajectory file")
        if path.suffix == ".npy":
            arr = np.load(io.BytesIO(data), allow_pickle=False)
        else:
            arr = np.genfromtxt(io.StringIO(data.decode("utf-8")), delimiter=",", comments="#", dtype=float)
            if arr.ndim == 2 and np.isnan(arr[0]).all():
                arr = arr[1:]  # a header line
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except (OSError, ValueError, EOFError) as exc:  # UnicodeDecodeError is a ValueError
        raise InputError(f"{where}: cannot read trajectory file {op.path!r} ({str(exc)[:120]})") from None
    arr = np.asarray(arr, dtype=float)
    if arr.ndim != 2 or arr.shape[1] < 2 or arr.shape[0] < 2:
        raise InputError(f"{where}: trajectory file {op.path!r} must have two columns t, x_d and at least 2 rows, "
                         f"got shape {arr.shape}")
    t, x = arr[:, 0], arr[:, 1]
    if not (np.isfinite(t).all() and np.isfinite(x).all()):
        raise InputError(f"{where}: trajectory file {op.path!r} holds non-finite values")
    if not (np.diff(t) > 0).all():
        raise InputError(f"{where}: trajectory file {op.path!r} times must be strictly increasing")
    return t, x


# --------------------------------------------------------------------------------------------
# helpers


def _validate(model: type[StrictModel], data: dict[str, Any], where: str) -> Any:
    """``model`` validated from ``data``; a failure is one sentence located under ``where``."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise InputError(error_sentence(exc, model, prefix=where)) from None
