"""The Rust half of the spacehil package (PyO3). Use the `spacehil` module's functions;
these are their building blocks, with summaries as JSON text and streams as dicts of
NumPy arrays."""

from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

__version__: str

class ScenarioError(ValueError):
    """args: (text, file, line, key, message)."""

class RunError(RuntimeError): ...
class LogError(ValueError): ...

Streams = Dict[str, Dict[str, np.ndarray]]

def scenario_facts(path: Path, overrides: Optional[str] = None, check: bool = False) -> str:
    """What the scenario sets up, as JSON; `check` also builds the plant and the GNC."""

def run(
    path: Path,
    overrides: Optional[str] = None,
    duration_s: Optional[float] = None,
    seed: Optional[int] = None,
    log: Optional[Path] = None,
    force: bool = False,
) -> Tuple[str, Optional[str], Streams, List[str], Optional[int]]:
    """(summary JSON, error JSON (kind, role, message, retryable) or None, streams, joint
    names, log messages or None)."""

def read_log(
    path: Path,
) -> Tuple[Streams, List[str], Dict[str, str], Dict[str, str], Optional[str]]:
    """(streams, joint names, run metadata, summary metadata, truncation or None)."""

def montecarlo(
    path: Path,
    out: Path,
    runs: Optional[int] = None,
    jobs: int = 1,
    seed: Optional[int] = None,
    duration_s: Optional[float] = None,
    logs: bool = False,
    restart: bool = False,
) -> Tuple[str, bool, float]:
    """(summary.json text, interrupted, wall seconds)."""

def dynamics(
    urdf: Path,
    q: List[float],
    u: List[float],
    tau: Optional[List[float]] = None,
    udot: Optional[List[float]] = None,
) -> Dict[str, object]:
    """joint_order, H, C, C_u, udot_fd, tau_id, kinetic_energy, P, L, system_com."""
