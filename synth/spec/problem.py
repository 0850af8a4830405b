"""Problem files: the schema of a teleoperator design task (docs/problem-format.md).

The pydantic models below describe a problem YAML key by key (``extra="forbid"``, strict
numbers; see :mod:`synth.spec.fields`); :func:`synth.spec.load.load_problem` reads, overrides
and validates a file against :class:`ProblemFile` and returns the resolved :class:`Problem`.
Every quantity is in SI units: kg, N·s/m, N/m, rad/s, s, Hz only where the key says ``_hz``.

A problem holds one joint (top-level ``robot`` and ``controller``) or several (``joints:``, each
with its own ``robot`` and ``controller`` and optionally its own ``environments``,
``objective``, ``constraints`` and ``scenarios``, see :class:`JointSpec`).  A loaded
:class:`Problem` always has at least one resolved :class:`Joint`, whose sections are all set
(none is ``None``), so later stages see one shape.

A robot value may be a range ``[lo, hi]`` for a robust design: the design is then certified over
the whole box of plants (see :meth:`Robot.corners`).
"""

from __future__ import annotations

import itertools
import math
from typing import Annotated, Literal, Union

from pydantic import ConfigDict, Field, ValidationInfo, field_validator, model_validator

from synth.spec.fields import Finite, NonNeg, NonNegOrRange, PlainName, Positive, StrictModel, check_range, format_value
from synth.spec.fields import ArmDamping, ArmMass, Damping, Gain, Mass, Stiffness
from synth.spec.fields import limited as _lim
from synth.spec.uncertainty import Uncertainty, widen

__all__ = ["GAIN_NAMES", "Arm", "Bounds", "Constraints", "Controller", "Environment", "FrictionCompensation",
           "GainValues", "Joint", "JointSpec", "Objective", "Problem", "ProblemFile", "Robot", "Scenario",
           "default_bounds", "gain_bounds"]


GAIN_NAMES: tuple[str, ...] = ("k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c")
"""The seven controller parameters, in the order every table and Parquet file uses."""


class Arm(StrictModel):
    """One manipulator of the pair, after gravity and friction compensation.

    Attributes
    ----------
    mass : float or [lo, hi]
        Moving mass ``m`` in kg (a range for a robust design).
    damping : float or [lo, hi]
        Viscous damping ``b`` in N·s/m (a range for a robust design).
    coulomb : float
        Coulomb friction level ``f_C`` in N (simulation only).
    dahl_stiffness : float
        Stiffness ``sigma`` of the Dahl friction model in N/m (simulation only).
    gravity : float
        Constant gravity load in N (simulation only).
    encoder_resolution : float or None
        Encoder quantum ``q`` in m; quantization and the force-noise limit use it.
    """

    mass: ArmMass
    damping: ArmDamping
    coulomb: Annotated[NonNeg, _lim("force", "a plausible friction force")] = 0.0
    dahl_stiffness: Annotated[Positive, _lim("stiffness", "a plausible stiffness")] = 2.0e4
    gravity: Annotated[Finite, _lim("force", "a plausible gravity load")] = 0.0
    encoder_resolution: Annotated[Positive, _lim("encoder_resolution", "a plausible encoder quantum")] | None = None

    _ranges = field_validator("mass", "damping")(check_range)

    def nominal(self) -> tuple[float, float]:
        """``(mass, damping)`` at the centre of any ranges, kg and N·s/m."""
        return _mid(self.mass), _mid(self.damping)


class Robot(StrictModel):
    """The master (held by the user) and the slave (touching the environment); ``uncertainty``
    widens every scalar mass and damping into a range (on by default, see
    :class:`~synth.spec.uncertainty.Uncertainty`)."""

    master: Arm
    slave: Arm
    uncertainty: Uncertainty = Uncertainty()

    def is_robust(self) -> bool:
        """True when the box of plants has more than one corner (a range or an uncertainty)."""
        return len(self.corners()) > 1

    def corners(self) -> list[tuple[float, float, float, float]]:
        """Every vertex ``(m_m, b_m, m_s, b_s)`` of the box of plants, ranges as written and
        scalars widened by ``uncertainty`` (one entry when nominal)."""
        u_m, u_b = self.uncertainty.mass, self.uncertainty.damping
        axes = [widen(self.master.mass, u_m), widen(self.master.damping, u_b), widen(self.slave.mass, u_m),
                widen(self.slave.damping, u_b)]
        return [tuple(c) for c in itertools.product(*axes)]  # type: ignore[misc]

    def nominal(self) -> tuple[float, float, float, float]:
        """``(m_m, b_m, m_s, b_s)`` at the centre of the box."""
        return (*self.master.nominal(), *self.slave.nominal())


class GainValues(StrictModel):
    """Controller parameters; a missing gain is 0 (``w0`` has no neutral value and is required
    unless it is free).

    Attributes
    ----------
    k : float
        Position coupling stiffness, N/m (>= 0).
    w0 : float or None
        Cut-off of the derivative filters ``F1 = 1/(1 + s/w0)``, ``F2 = F1**2``, rad/s (> 0).
    m_m_ff, m_s_ff : float
        Inertia feed-forward on master / slave, kg (may be negative).
    b_m_ff, b_s_ff : float
        Damping feed-forward on master / slave, N·s/m (negative adds damping).
    b_c : float
        Coupling damper, N·s/m: the coupling becomes ``k/s + b_c``.
    """

    k: Annotated[NonNeg, _lim("gain", "a plausible gain")] = 0.0
    w0: Annotated[Positive, _lim("w0", "a plausible filter cut-off")] | None = None
    m_m_ff: Gain = 0.0
    b_m_ff: Gain = 0.0
    m_s_ff: Gain = 0.0
    b_s_ff: Gain = 0.0
    b_c: Gain = 0.0

    def stated(self, name: str) -> bool:
        """True when the file (or an override) gave gain ``name`` a value.

        Parameters
        ----------
        name : str
            One of :data:`GAIN_NAMES`.

        Returns
        -------
        bool
        """
        return name in self.model_fields_set and getattr(self, name) is not None


class Bounds(StrictModel):
    """Search box ``[lo, hi]`` for each free gain (SI units as in :class:`GainValues`)."""

    k: list[Annotated[NonNeg, _lim("gain", "a plausible gain")]] | None = None
    w0: list[Annotated[Positive, _lim("w0", "a plausible filter cut-off")]] | None = None
    m_m_ff: list[Gain] | None = None
    b_m_ff: list[Gain] | None = None
    m_s_ff: list[Gain] | None = None
    b_s_ff: list[Gain] | None = None
    b_c: list[Gain] | None = None

    @field_validator("*")
    @classmethod
    def _pair(cls, v: list[float] | None) -> list[float] | None:
        if v is None:
            return v
        if len(v) != 2:
            raise ValueError(f"must be [lo, hi], got {format_value(v)}")
        if not v[0] < v[1]:
            raise ValueError(f"must be [lo, hi] with lo < hi, got {format_value(v)}")
        return v


class FrictionCompensation(StrictModel):
    """Dahl-model friction compensator; ``level`` is ``f_D / f_C``."""

    model: Literal["dahl"] = "dahl"
    level: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, le=2)] = 1.0


class Controller(StrictModel):
    """The position-exchange controller and what ``solve`` may change.

    Attributes
    ----------
    rate_hz : float or None
        Loop rate of the sampled controller, certified by the exact sampled-data criterion
        (docs/theory.md §2b); ``None`` for the continuous controller of the paper.
    delay_s : float
        Extra transport delay, s: a whole number of samples ``d = delay_s·rate_hz``.
    gains : GainValues
        Current or starting gains.
    free : list of str
        Gains ``solve`` may choose (none unless listed: ``solve`` needs them); the rest stay
        at ``gains``.
    bounds : Bounds
        Search box of the free gains (defaults in :func:`default_bounds`).
    """

    rate_hz: Annotated[Positive, _lim("rate_hz", "a plausible loop rate")] | None = None
    delay_s: Annotated[NonNeg, _lim("delay_s", "a plausible transport delay")] = 0.0
    gains: GainValues = GainValues()
    free: list[Literal["k", "w0", "m_m_ff", "b_m_ff", "m_s_ff", "b_s_ff", "b_c"]] = []
    bounds: Bounds = Bounds()
    friction_compensation: FrictionCompensation | None = None

    @field_validator("free")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError(f"lists a gain twice, got {v}")
        return v

    @field_validator("delay_s")
    @classmethod
    def _delay_needs_rate(cls, v: float, info: ValidationInfo) -> float:
        rate = info.data.get("rate_hz")
        if v > 0 and rate is None:
            raise ValueError(f"needs controller.rate_hz (the delay model is that of a sampled controller; "
                             f"without rate_hz the controller is continuous), got {v!r}")
        if v > 0 and abs(v * rate - round(v * rate)) > 1e-6:
            raise ValueError(f"must be a whole number of samples (a multiple of 1/rate_hz = {1 / rate:g} s; "
                             f"the sampled certificate is exact for whole-sample delays z^-d), got {v!r}")
        return v

    @property
    def delay_samples(self) -> int:
        """Whole samples of output delay ``d`` of the sampled controller (``delay_s·rate_hz``), 0
        when continuous."""
        return 0 if self.rate_hz is None else int(round(self.delay_s * self.rate_hz))

    @property
    def tau(self) -> float:
        """Delay of the continuous half-period model of a sampled loop, s: ``1/(2 rate_hz) +
        delay_s``, 0 when continuous. The transparency objective uses it (its band lies far
        below Nyquist), as does the comparison with the old stability model (docs/theory.md §3);
        stability is never certified with it."""
        if self.rate_hz is None:
            return 0.0
        return 0.5 / self.rate_hz + self.delay_s


class Environment(StrictModel):
    """A passive environment ``z_e = mass·s + damping + stiffness/s``."""

    stiffness: Stiffness
    damping: Damping = 0.0
    mass: Mass = 0.0
    weight: Annotated[Positive, _lim("weight", "a plausible weight")] = 1.0
    name: str | None = None

    @model_validator(mode="after")
    def _not_zero(self) -> "Environment":
        if self.stiffness == 0 and self.damping == 0 and self.mass == 0:
            raise ValueError("an environment needs a stiffness, damping or mass > 0 (free space has z_e = 0, "
                             "where the relative metric is undefined)")
        return self


class Objective(StrictModel):
    """Transparency objective over a band.

    ``metric``: ``log`` (default, mean ``|ln(z_t/z_e)|^2``), ``magnitude_db`` (mean squared dB
    error), ``relative`` (mean ``|z_t/z_e - 1|^2``), ``worst_case`` (max of ``|ln(z_t/z_e)|`` over
    band and environments).  ``robust`` says how a robust design aggregates the box: ``worst``
    corner or ``mean`` over corners.
    """

    band_hz: list[Positive] = [0.1, 10.0]
    points: Annotated[int, Field(strict=True, ge=2, le=10000)] = 50
    metric: Literal["log", "magnitude_db", "relative", "worst_case"] = "log"
    robust: Literal["worst", "mean"] = "worst"

    @field_validator("band_hz")
    @classmethod
    def _band(cls, v: list[float]) -> list[float]:
        if len(v) != 2 or not v[0] < v[1]:
            raise ValueError(f"must be [lo, hi] in Hz with 0 < lo < hi, got {format_value(v)}")
        return v


class Constraints(StrictModel):
    """Extra requirements on a design.

    Attributes
    ----------
    margin : float
        Required Llewellyn margin: ``eta >= 1 + margin`` away from DC is not asked; instead the
        quadratic form of 3c must exceed ``margin`` times its scale, and 3a/3b must exceed
        ``margin`` times the plant damping (dimensionless, 0 = the boundary).
    force_noise_rms_max : float or None
        Largest RMS force (N) that encoder quantization may put on the user through the
        discrete velocity and acceleration estimators.
    """

    margin: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0, lt=1)] = 0.0
    force_noise_rms_max: Positive | None = None


class Scenario(StrictModel):
    """A time-domain run (docs/problem-format.md); its fields are checked by
    :func:`synth.spec.scenario.parse_scenario` when it is simulated."""

    model_config = ConfigDict(extra="allow", strict=True, frozen=True)
    name: PlainName


class JointSpec(StrictModel):
    """One entry of ``joints:`` as written: a section left out (``None``) is the problem's."""

    name: PlainName = "joint"
    robot: Robot
    controller: Controller
    environments: list[Environment] | None = None
    objective: Objective | None = None
    constraints: Constraints | None = None
    scenarios: list[Scenario] | None = None


class Joint(StrictModel):
    """One resolved joint: its own robot and controller, the problem's shared sections filled in.

    Attributes
    ----------
    name : str
        Unique within the problem (the problem's name for a single-joint problem).
    robot : Robot
    controller : Controller
    environments : list of Environment
        Never empty after loading.
    objective : Objective
    constraints : Constraints
    scenarios : list of Scenario
        Possibly empty (the built-in scenarios are used then).
    """

    name: str
    robot: Robot
    controller: Controller
    environments: list[Environment]
    objective: Objective
    constraints: Constraints
    scenarios: list[Scenario]


_NAME = PlainName


class ProblemFile(StrictModel):
    """A problem YAML as written (docs/problem-format.md): one joint or a ``joints:`` list."""

    name: _NAME
    description: str | None = None
    robot: Robot | None = None
    controller: Controller | None = None
    joints: list[JointSpec] | None = None
    environments: list[Environment] = Field(default_factory=list)
    objective: Objective = Objective()
    constraints: Constraints = Constraints()
    scenarios: list[Scenario] = Field(default_factory=list)

    @model_validator(mode="after")
    def _shape(self) -> "ProblemFile":
        single = self.robot is not None or self.controller is not None
        if single and self.joints:
            raise ValueError("give either robot/controller (one joint) or joints:, not both")
        if not single and not self.joints:
            raise ValueError("needs robot and controller (one joint) or a non-empty joints: list")
        if single and (self.robot is None or self.controller is None):
            missing = "robot" if self.robot is None else "controller"
            raise ValueError(f"{missing}: required for a single-joint problem")
        return self


class Problem(StrictModel):
    """A loaded problem (from :func:`synth.spec.load.load_problem`): one or more resolved joints.

    Attributes
    ----------
    name : str
        A plain name: letters, digits, ``-``, ``_``, inner spaces (it names the results folder).
    description : str or None
    joints : list of Joint
        Never empty; each has its ``environments``, ``objective``, ``constraints`` and
        ``scenarios`` set.
    environments, objective, constraints, scenarios
        The problem-level sections as written (each joint holds its resolved copy).
    source : str or None
        The YAML file it was read from (None for a mapping).
    """

    name: _NAME
    description: str | None = None
    joints: Annotated[list[Joint], Field(min_length=1)]
    environments: list[Environment] = Field(default_factory=list)
    objective: Objective = Objective()
    constraints: Constraints = Constraints()
    scenarios: list[Scenario] = Field(default_factory=list)
    source: str | None = None


# --------------------------------------------------------------------------------------------
# Defaults and derived facts


def default_bounds(name: str, robot: Robot) -> tuple[float, float]:
    """Search box for a free gain when the problem gives none, SI units.

    ``k`` in [10, 1e4] N/m, ``w0`` in 2π·[1, 100] rad/s, inertia feed-forward in [0, 1.5 m]
    of the arm it cancels, damping feed-forward in [-b, b], ``b_c`` in [0, 50] N·s/m.

    Parameters
    ----------
    name : str
        One of :data:`GAIN_NAMES`.
    robot : Robot
        The arms (their nominal mass and damping scale the feed-forward boxes).

    Returns
    -------
    (float, float)
        ``(lo, hi)``.
    """
    m_m, b_m, m_s, b_s = robot.nominal()
    return {
        "k": (10.0, 1.0e4),
        "w0": (2 * math.pi * 1.0, 2 * math.pi * 100.0),
        "m_m_ff": (0.0, 1.5 * max(m_m, 1e-6)),
        "b_m_ff": (-max(b_m, 1e-6), max(b_m, 1e-6)),
        "m_s_ff": (0.0, 1.5 * max(m_s, 1e-6)),
        "b_s_ff": (-max(b_s, 1e-6), max(b_s, 1e-6)),
        "b_c": (0.0, 50.0),
    }[name]


def gain_bounds(joint: Joint | JointSpec) -> dict[str, tuple[float, float]]:
    """Bounds of every free gain of ``joint``: the problem's, else :func:`default_bounds`.

    Parameters
    ----------
    joint : Joint or JointSpec
        Its ``controller.free`` gains are bounded.

    Returns
    -------
    dict
        Gain name → ``(lo, hi)`` in SI units, in ``controller.free`` order.
    """
    out: dict[str, tuple[float, float]] = {}
    for name in joint.controller.free:
        given = getattr(joint.controller.bounds, name)
        out[name] = (float(given[0]), float(given[1])) if given is not None else default_bounds(name, joint.robot)
    return out


def _mid(v: float | list[float]) -> float:
    return 0.5 * (v[0] + v[1]) if isinstance(v, list) else float(v)

