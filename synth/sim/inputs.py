"""Resolution of a simulation's inputs: the joint, the gains and the scenario.

Gains come from a :class:`~synth.model.twoport.Gains`, a mapping, a ``result.json`` written by
``synth solve`` or the joint's ``controller.gains``; scenarios from a name (the problem's
``scenarios:``, then the built-ins), a mapping or a :class:`~synth.spec.scenario.ScenarioSpec`.
Every defect is one :class:`~synth.errors.InputError` sentence.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from synth.errors import InputError
from synth.files import read_text_file
from synth.model.twoport import Gains, joint_gains
from synth.spec.problem import Joint, Problem
from synth.spec.scenario import EXPERIMENTS, ScenarioSpec, builtin, parse_scenario

__all__ = ["resolve_gains", "resolve_scenario", "scenario_names", "select_joint"]


def select_joint(problem: Problem, joint: str | Joint | None) -> Joint:
    """The joint named ``joint`` (default the first).

    Parameters
    ----------
    problem : Problem
        The validated problem.
    joint : str, Joint or None
        A joint name, a joint (returned as is) or None for the first joint.

    Returns
    -------
    Joint
    """
    if isinstance(joint, Joint):
        return joint
    joints = problem.joints or []
    if joint is None:
        return joints[0]
    for j in joints:
        if j.name == joint:
            return j
    raise InputError(f"joint: must be one of {', '.join(j.name for j in joints)}, got {joint!r}")


def resolve_gains(gains: Any, joint: Joint, only_joint: bool = True) -> Gains:
    """Gains from a :class:`Gains`, a mapping, a result.json path, or None (``controller.gains``).

    A result.json is matched by joint name; when ``only_joint`` (the problem has one joint) a
    result with a single joint of another name is accepted too.

    Parameters
    ----------
    gains : Gains, dict, str, Path or None
        A mapping overrides the joint's ``controller.gains`` key by key (SI units).
    joint : Joint
        The joint the gains are for.
    only_joint : bool
        The problem has this one joint.

    Returns
    -------
    Gains
    """
    if gains is None:
        return joint_gains(joint)
    if isinstance(gains, Gains):
        return gains
    if isinstance(gains, dict):
        base = joint_gains(joint).as_dict()
        bad = [k for k in gains if k not in base]
        if bad:
            raise InputError(f"gains.{bad[0]}: unknown gain (allowed: {', '.join(base)})")
        for k, v in gains.items():
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise InputError(f"gains.{k}: must be a finite number, got {v!r}")
        return Gains.from_dict({**base, **gains})
    if isinstance(gains, (str, Path)):
        return _gains_from_result(Path(gains), joint, only_joint)
    raise InputError(f"gains: must be a mapping of gains or a result.json path, got {type(gains).__name__}")


def _gains_from_result(path: Path, joint: Joint, only_joint: bool) -> Gains:
    """The verified gains of ``joint`` in the result.json at ``path``."""
    try:  # the one bounded reader (synth.files): a regular file of at most 1 MiB
        text = read_text_file(path, "a result.json written by synth solve", "no such result file (run synth solve first)")
    except InputError as exc:
        raise InputError(f"--gains {exc}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        raise InputError(f"--gains {path}: not a result.json file (cannot parse JSON)") from None
    joints = data.get("joints") if isinstance(data, dict) else None
    if not isinstance(joints, list) or not joints:
        raise InputError(f"--gains {path}: has no joints list (expected a result.json written by synth solve)")
    entry = next((e for e in joints if isinstance(e, dict) and e.get("name") == joint.name), None)
    if entry is None:
        entry = joints[0] if len(joints) == 1 and only_joint else None
    if entry is None:
        names = [e.get("name") for e in joints if isinstance(e, dict)]
        raise InputError(f"--gains {path}: has no joint named {joint.name!r} (it has {names})")
    g = entry.get("gains")
    if not isinstance(g, dict):
        raise InputError(f"--gains {path}: joint {entry.get('name')!r} has no verified gains (gains is null)")
    return resolve_gains({k: v for k, v in g.items() if v is not None}, joint)


def resolve_scenario(problem: Problem, joint: Joint, scenario: Any) -> ScenarioSpec:
    """A validated scenario from a name, a mapping, a :class:`ScenarioSpec` or None.

    Parameters
    ----------
    problem : Problem
        The problem (its folder resolves relative trajectory files).
    joint : Joint
        The joint whose scenarios are searched first.
    scenario : str, dict, ScenarioSpec or None
        None is the joint's first scenario (else ``rubber-band``); a name is looked up in the
        joint's scenarios, then in the built-ins.

    Returns
    -------
    ScenarioSpec
    """
    if isinstance(scenario, ScenarioSpec):
        return scenario
    base = Path(problem.source).parent if problem.source else None
    defined = list(joint.scenarios or [])
    where = "scenarios"
    names = [j.name for j in problem.joints or []]
    if len(names) > 1 and defined and defined != list(problem.scenarios) and joint.name in names:
        where = f"joints.{names.index(joint.name)}.scenarios"
    if isinstance(scenario, dict):
        return parse_scenario(scenario, "scenario", base)
    if scenario is None:
        return parse_scenario(defined[0], f"{where}.0", base) if defined else builtin("rubber-band")
    if isinstance(scenario, str):
        for i, s in enumerate(defined):
            if s.name == scenario:
                return parse_scenario(s, f"{where}.{i}", base)
        from synth.spec.scenario import BUILTIN

        if scenario in BUILTIN:
            return builtin(scenario)
        names = [s.name for s in defined] + [n for n in BUILTIN if n not in {s.name for s in defined}]
        raise InputError(f"--scenario: must be one of {', '.join(names)}, got {scenario!r}")
    raise InputError(f"scenario: must be a name or a mapping, got {type(scenario).__name__}")


def scenario_names(joint: Joint) -> list[str]:
    """The joint's scenario names, or the built-in experiments when it defines none.

    Parameters
    ----------
    joint : Joint

    Returns
    -------
    list of str
    """
    return [s.name for s in joint.scenarios] if joint.scenarios else list(EXPERIMENTS)
