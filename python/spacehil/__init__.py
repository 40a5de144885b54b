"""spacehil from Python: scenarios, runs, Monte Carlo campaigns, logs and the multibody
dynamics of *Design of a versatile space manipulator functional engineering simulator for
IOS*, on the same Rust code as the ``spacehil`` command line.

    import spacehil
    r = spacehil.run("config/scenarios/motion_sync.toml", duration_s=20)
    print(r.summary.success, r.truth["ee_error_axial_m"][-1])

Streams (``RunResult.truth``, ``.measurement``, ``.command``, ``.telemetry`` and the same
in ``LogData``) are dicts of NumPy arrays named by the interface's fields: ``(n,)`` for a
scalar field, ``(n, width)`` for an array field; joint arrays are cut to the robot's joints
(in ``joint_names`` order), flexible-link arrays to the run's flexible links. Every stream
has ``tick``, ``t_ns`` and ``t_s`` (simulation time). Units and frames are in the names
(``_m``, ``_rad``, ``_o`` for the simulation frame O, ``_b`` for the base frame B).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from os import PathLike, fspath
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _spacehil

__version__: str = _spacehil.__version__

__all__ = [
    "Scenario",
    "ScenarioError",
    "RunError",
    "LogError",
    "run",
    "RunResult",
    "RunSummary",
    "Failure",
    "FaultReport",
    "FinalError",
    "FlexOffset",
    "FlexSummary",
    "ContactSummary",
    "ContactPairSummary",
    "GraspSummary",
    "IntegrationSummary",
    "ReferenceError",
    "montecarlo",
    "read_log",
    "LogData",
    "to_dataframe",
    "dynamics",
    "Dynamics",
]

PathType = Union[str, "PathLike[str]"]
Overrides = Mapping[str, Union[int, float, Sequence[float]]]
Stream = Dict[str, np.ndarray]


class ScenarioError(ValueError):
    """A scenario (or its robot, or an override) that does not validate.

    ``file``, ``line`` (None where the place is not a line) and ``key`` (the dotted key,
    e.g. ``run.dt_ns``, or None) say where; ``message`` says what was expected.
    """

    def __init__(self, text: str, file: Optional[str] = None, line: Optional[int] = None,
                 key: Optional[str] = None, message: Optional[str] = None):
        super().__init__(text)
        self.file = file
        self.line = line
        self.key = key
        self.message = message if message is not None else text


class RunError(RuntimeError):
    """A run that stopped before its end; ``result`` holds what it did until then.

    ``kind`` says how it failed (``"diverged"``, ``"bad_command"``, ``"stalled"``, ...: the
    kinds of ``spacehil run --error-json``), ``role`` which participant failed (``"plant"``,
    ``"gnc"``, ``"recorder"`` or None), ``retryable`` whether it failed for the machine
    rather than for what it simulates."""

    def __init__(
        self,
        text: str,
        result: Optional["RunResult"] = None,
        kind: Optional[str] = None,
        role: Optional[str] = None,
        retryable: bool = False,
    ):
        super().__init__(text)
        self.result = result
        self.kind = kind
        self.role = role
        self.retryable = retryable


class LogError(ValueError):
    """A file that is not a readable spacehil log."""


def _call(f, *args, **kwargs):
    """Calls into Rust, raising this module's exceptions."""
    try:
        return f(*args, **kwargs)
    except _spacehil.ScenarioError as e:
        raise ScenarioError(*e.args) from None
    except _spacehil.LogError as e:
        raise LogError(*e.args) from None
    except _spacehil.RunError as e:
        raise RunError(*e.args) from None


def _overrides_json(overrides: Optional[Overrides]) -> Optional[str]:
    if not overrides:
        return None
    clean: Dict[str, Any] = {}
    for k, v in overrides.items():
        if isinstance(v, (list, tuple, np.ndarray)):
            clean[str(k)] = [float(x) for x in v]
        elif isinstance(v, (bool, np.bool_)):
            raise ScenarioError(f"overrides: {k}: expected a number, got {v!r}", key=str(k))
        elif isinstance(v, (int, np.integer)):
            clean[str(k)] = int(v)
        elif isinstance(v, (float, np.floating)):
            clean[str(k)] = float(v)
        else:
            raise ScenarioError(
                f"overrides: {k}: expected a number or a list of numbers, got {v!r}", key=str(k)
            )
    return json.dumps(clean)


class Scenario:
    """A scenario file, validated on construction (``ScenarioError`` with file, line and
    key otherwise), with optional overrides: ``{"dotted.key": number or list}``, as in
    ``spacehil run --overrides``."""

    def __init__(self, path: PathType, overrides: Optional[Overrides] = None):
        self.path = Path(fspath(path))
        self.overrides: Dict[str, Any] = dict(overrides or {})
        facts = json.loads(
            _call(_spacehil.scenario_facts, self.path, _overrides_json(self.overrides))
        )
        self.robot = Path(facts["robot"])
        self.dt_ns: int = facts["dt_ns"]
        self.control_period_ns: int = facts["control_period_ns"]
        self.duration_s: float = facts["duration_s"]
        self.ticks: int = facts["ticks"]
        self.seed: int = facts["seed"]
        self.contact: bool = facts["contact"]

    def check(self) -> Dict[str, Any]:
        """Builds the plant and the flight software as ``spacehil check`` does (raising
        ``ScenarioError`` for what only they see) and returns what the scenario sets up:
        robot, joints, total mass, timing, flexible links."""
        return json.loads(
            _call(_spacehil.scenario_facts, self.path, _overrides_json(self.overrides), True)
        )

    def __repr__(self) -> str:
        extra = f", overrides={self.overrides!r}" if self.overrides else ""
        return f"Scenario({str(self.path)!r}{extra})"


@dataclass(frozen=True)
class FinalError:
    """The true end-effector errors at the end of the run."""

    axial_m: float
    normal_m: float
    attitude_deg: float


@dataclass(frozen=True)
class FlexOffset:
    """How far flexibility moved the end-effector from the rigid arm's pose."""

    peak_m: float
    rms_m: float
    peak_deg: float


@dataclass(frozen=True)
class FlexSummary:
    """One flexible link's peaks."""

    link: str
    peak_tip_deflection_m: float
    peak_tip_rotation_rad: float
    peak_elastic_energy_j: float


@dataclass(frozen=True)
class ContactPairSummary:
    """One pair of shapes that may touch."""

    a: str
    b: str
    begins: int
    peak_normal_force_n: float
    max_penetration_m: float
    contact_s: float
    cores_overlapped: int


@dataclass(frozen=True)
class ContactSummary:
    """Contact over the run (scenarios with ``[contact]``)."""

    begins: int
    peak_normal_force_n: float
    contact_s: float
    first_contact_s: Optional[float]
    base_rate_change_deg_s: float
    impulse_n_s: float
    angular_impulse_n_m_s: float
    target_speed_m_s: float
    pairs: List[ContactPairSummary]
    #: Ticks with more contact points touching than the truth carries (8): the truth and
    #: the log miss the rest.
    ticks_cut_in_truth: int = 0


@dataclass(frozen=True)
class GraspSummary:
    """The capture phase over the run (scenarios with ``[gnc.grasp]``)."""

    #: When every finger touched the target (staying so for 0.5 s) [s], or None.
    grasp_s: Optional[float]
    #: When the flight software reported the grasp detected [s], or None (never, or no
    #: telemetry seen: a run in two processes without a log).
    detected_s: Optional[float]
    held: bool
    finger_off_ticks: int
    #: Largest displacement [m] and rotation [deg] of the target in the hand since the grasp.
    slip_m: float
    slip_deg: float
    peak_finger_force_n: float
    peak_effort_joint: str
    peak_effort_fraction: float
    target_rate_deg_s: float
    base_rate_deg_s: float
    stack_rate_deg_s: float


@dataclass(frozen=True)
class ReferenceError:
    """The end-effector's distance to the reference run at a tenth of the tolerance
    (``run.error_reference = true``): at the end and the largest, [m] and [rad]."""

    end_m: float
    end_rad: float
    largest_m: float
    largest_rad: float


@dataclass(frozen=True)
class IntegrationSummary:
    """The adaptive integrator over the run (``run.integrator`` ``dormand_prince``, the
    default for a rigid robot, or ``bogacki_shampine``)."""

    method: str
    steps: int
    rejected: int
    evaluations: int
    #: The smallest accepted step [s], when it started [s], and the largest [s].
    smallest_step_s: float
    smallest_step_at_s: float
    largest_step_s: float
    #: Control periods run at the fixed step because contact was near.
    fixed_periods: int
    #: Steps at the smallest step (1 us) accepted beyond the tolerance.
    forced: int
    #: The end-effector's estimated global error at the end (its order) [m], [rad].
    ee_error_estimate_m: float
    ee_error_estimate_rad: float
    #: With ``run.error_reference = true``.
    reference: Optional[ReferenceError] = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "IntegrationSummary":
        r = d.get("reference")
        return cls(**{**d, "reference": ReferenceError(**r) if r else None})


@dataclass(frozen=True)
class Latencies:
    """Quantiles of a duration measured each tick [us], over ``count`` ticks."""

    count: int
    p50_us: float
    p99_us: float
    p999_us: float
    max_us: float


@dataclass(frozen=True)
class TimingSummary:
    """A run's timing on the wall clock: the flight software's response (Measurement out
    to Command in), the deadline misses, and in realtime how late the bench clock woke."""

    response: Latencies
    deadline_misses: int
    wake_late: Optional[Latencies] = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TimingSummary":
        w = d.get("wake_late")
        return cls(
            response=Latencies(**d["response"]),
            deadline_misses=d["deadline_misses"],
            wake_late=Latencies(**w) if w else None,
        )


@dataclass(frozen=True)
class FaultReport:
    """A scenario's ``[[faults]]`` entry (``fault``: its target and kind, as ``"gyro
    stuck"``) and when it was active [s] (None: not reached, or to the end)."""

    fault: str
    began_s: Optional[float] = None
    ended_s: Optional[float] = None


@dataclass(frozen=True)
class Failure:
    """Why a run failed, typed: ``kind`` (``"diverged"``, ``"bad_command"``, ``"stalled"``,
    ...: the kinds of ``spacehil run --error-json``), ``role`` (the participant that failed,
    or None) and ``message``."""

    kind: str
    role: Optional[str]
    message: str


@dataclass(frozen=True)
class RunSummary:
    """What a run gave: the same fields as ``spacehil run --summary-json``."""

    completed: bool
    end: str
    ticks_done: int
    ticks_total: int
    sim_s: float
    wall_s: float
    deadline_misses: int
    rejected_commands: int
    limit_events: int
    ee_position_o: np.ndarray
    stream_digest: str
    final_error: FinalError
    settle_time_s: Optional[float]
    #: Eq. 7 of the paper: errors within tolerance from the settle time on.
    success: bool
    peak_joint_effort: np.ndarray
    peak_base_force_n: float
    peak_base_torque_nm: float
    #: Rows of (t_s, axial_m, normal_m, attitude_deg) every 0.1 s.
    error_series: np.ndarray
    flex: List[FlexSummary]
    ee_flex_offset: FlexOffset
    contact: Optional[ContactSummary]
    #: With ``[gnc.grasp]``; ``success`` then also asks the capture criteria of ``[success]``.
    grasp: Optional[GraspSummary] = None
    #: With an adaptive integrator.
    integration: Optional[IntegrationSummary] = None
    #: Wall-clock figures: they differ from run to run.
    timing: Optional[TimingSummary] = None
    #: The scenario's faults and when each was active.
    faults: List[FaultReport] = field(default_factory=list)
    #: Processes that tried to take part without the run's secret, ignored.
    intruders: List[str] = field(default_factory=list)
    #: Why the run failed (None when it did not).
    error: Optional[Failure] = None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "RunSummary":
        c = d.get("contact")
        contact = None
        if c is not None:
            pairs = [ContactPairSummary(**p) for p in c["pairs"]]
            contact = ContactSummary(**{**c, "pairs": pairs})
        return cls(
            **{
                **d,
                "ee_position_o": np.asarray(d["ee_position_o"], dtype=float),
                "final_error": FinalError(**d["final_error"]),
                "peak_joint_effort": np.asarray(d["peak_joint_effort"], dtype=float),
                "error_series": np.asarray(d["error_series"], dtype=float).reshape(-1, 4),
                "flex": [FlexSummary(**f) for f in d["flex"]],
                "ee_flex_offset": FlexOffset(**d["ee_flex_offset"]),
                "contact": contact,
                "grasp": GraspSummary(**d["grasp"]) if d.get("grasp") else None,
                "integration": IntegrationSummary.from_dict(d["integration"])
                if d.get("integration")
                else None,
                "timing": TimingSummary.from_dict(d["timing"]) if d.get("timing") else None,
                "faults": [FaultReport(**f) for f in d.get("faults", [])],
                "intruders": list(d.get("intruders", [])),
                "error": Failure(**d["error"]) if d.get("error") else None,
            }
        )


@dataclass
class RunResult:
    """A run: its summary and its streams (dicts of arrays, see the module's doc)."""

    summary: RunSummary
    truth: Stream
    measurement: Stream
    command: Stream
    telemetry: Stream
    joint_names: List[str]
    #: The MCAP file written with ``log=``, and how many messages it holds.
    log: Optional[Path] = None
    log_messages: Optional[int] = None


def run(
    scenario: Union[Scenario, PathType],
    *,
    duration_s: Optional[float] = None,
    seed: Optional[int] = None,
    overrides: Optional[Overrides] = None,
    log: Optional[PathType] = None,
    force: bool = False,
) -> RunResult:
    """Runs the scenario in this process (plant and our GNC in lockstep, the GIL released):
    the same stream digest and summary as ``spacehil run --in-process`` and, with ``log``,
    the same MCAP bytes (an existing file is kept unless ``force``). ``overrides`` add to a
    ``Scenario``'s own. Raises ``RunError`` (with ``.result``) when the run stops early."""
    path, merged = _scenario_args(scenario, overrides)
    summary_json, error, streams, joints, messages = _call(
        _spacehil.run,
        path,
        _overrides_json(merged),
        None if duration_s is None else float(duration_s),
        seed,
        None if log is None else Path(fspath(log)),
        force,
    )
    result = RunResult(
        summary=RunSummary.from_dict(json.loads(summary_json)),
        truth=streams["truth"],
        measurement=streams["measurement"],
        command=streams["command"],
        telemetry=streams["telemetry"],
        joint_names=joints,
        log=None if log is None else Path(fspath(log)),
        log_messages=messages,
    )
    if error is not None:
        e = json.loads(error)
        raise RunError(
            e["message"], result, kind=e["kind"], role=e["role"], retryable=e["retryable"]
        )
    return result


def _scenario_args(scenario, overrides):
    if isinstance(scenario, Scenario):
        return scenario.path, {**scenario.overrides, **dict(overrides or {})}
    return Path(fspath(scenario)), dict(overrides or {})


def montecarlo(
    scenario: Union[Scenario, PathType],
    runs: Optional[int] = None,
    jobs: int = 1,
    seed: Optional[int] = None,
    out: Optional[PathType] = None,
    *,
    duration_s: Optional[float] = None,
    logs: bool = False,
    restart: bool = False,
) -> Dict[str, Any]:
    """A Monte Carlo campaign of the scenario's ``[montecarlo]`` table in this process
    (``jobs`` runs at a time, threads, the GIL released), written to the folder ``out`` as
    ``spacehil montecarlo --in-process`` writes it (a folder holding the same campaign
    resumes). Returns its ``summary.json`` as a dict. Ctrl-C stops it cleanly and raises
    ``KeyboardInterrupt`` after the outputs are written."""
    if isinstance(scenario, Scenario) and scenario.overrides:
        raise ValueError("montecarlo: the campaign disperses the scenario file itself; "
                         "a Scenario with overrides cannot be a campaign")
    if out is None:
        raise ValueError("montecarlo: give the campaign folder, out=...")
    path = scenario.path if isinstance(scenario, Scenario) else Path(fspath(scenario))
    text, interrupted, _wall_s = _call(
        _spacehil.montecarlo, path, Path(fspath(out)), runs, int(jobs), seed,
        None if duration_s is None else float(duration_s), logs, restart,
    )
    if interrupted:
        raise KeyboardInterrupt(f"campaign interrupted; {fspath(out)} holds the runs done so far")
    return json.loads(text)


@dataclass
class LogData:
    """The streams of a log (see the module's doc), its run metadata and its summary."""

    truth: Stream
    measurement: Stream
    command: Stream
    telemetry: Stream
    joint_names: List[str]
    metadata: Dict[str, str]
    summary: Dict[str, str]
    #: Why the file ends early (a killed recorder), or None for a complete log.
    truncated: Optional[str] = None


def read_log(path: PathType) -> LogData:
    """Reads an MCAP log of ``spacehil run --log`` (or ``run(log=...)``): the same arrays as
    the run gave. A truncated file gives what was flushed, and says so in ``truncated``."""
    streams, joints, metadata, summary, truncated = _call(
        _spacehil.read_log, Path(fspath(path))
    )
    return LogData(
        truth=streams["truth"],
        measurement=streams["measurement"],
        command=streams["command"],
        telemetry=streams["telemetry"],
        joint_names=joints,
        metadata=dict(metadata),
        summary=dict(summary),
        truncated=truncated,
    )


def to_dataframe(stream: Stream, joint_names: Optional[Sequence[str]] = None):
    """A stream as a pandas DataFrame indexed by ``t_s``: one column per scalar field and
    ``name[i]`` (``name[joint]`` for joint arrays, given ``joint_names``) per array element.
    Needs pandas (``pip install pandas``)."""
    try:
        import pandas as pd
    except ImportError as e:
        raise ImportError("to_dataframe needs pandas: pip install pandas") from e
    cols: Dict[str, np.ndarray] = {}
    joints = list(joint_names or [])
    for name, a in stream.items():
        if a.ndim == 1:
            cols[name] = a
        else:
            labels = joints if joints and a.shape[1] == len(joints) else range(a.shape[1])
            for i, label in enumerate(labels):
                cols[f"{name}[{label}]"] = a[:, i]
    return pd.DataFrame(cols).set_index("t_s")


@dataclass
class Dynamics:
    """The dynamics at one state (generalized coordinates ``[omega_B, r0_dot_I, qm_dot]``)."""

    joint_order: List[str]
    #: Generalized inertia matrix H(q).
    H: np.ndarray
    #: Coriolis and centrifugal matrix C(q, u).
    C: np.ndarray
    #: C(q, u) u from the Newton-Euler recursion.
    C_u: np.ndarray
    #: Forward dynamics: u_dot for ``tau``.
    udot_fd: np.ndarray
    #: Inverse dynamics: the generalized forces for ``udot``.
    tau_id: np.ndarray
    kinetic_energy: float
    #: Linear momentum in I, angular momentum about I's origin, system CoM in I.
    P: np.ndarray
    L: np.ndarray
    system_com: np.ndarray


def dynamics(
    urdf: PathType,
    q: Sequence[float],
    u: Sequence[float],
    tau: Optional[Sequence[float]] = None,
    udot: Optional[Sequence[float]] = None,
) -> Dynamics:
    """H, C, C u, forward dynamics (FD) and inverse dynamics (ID) of the free-floating robot
    in ``urdf`` at ``q = [r0_I (3), quat_wxyz (4), qm (n)]`` (base CoM position in I, base
    attitude B to I as a unit quaternion w, x, y, z, joint positions) and ``u = [omega_B
    (3), r0_dot_I (3), qm_dot (n)]``; ``tau = [n_B, f_I, joint efforts]`` for FD and
    ``udot`` for ID (zeros if omitted). The same numbers as ``spacehil dynamics``."""
    f = lambda v: None if v is None else [float(x) for x in np.asarray(v, dtype=float).ravel()]
    d = _call(_spacehil.dynamics, Path(fspath(urdf)), f(q), f(u), f(tau), f(udot))
    return Dynamics(**d)
