"""Type stubs of the native module ``pkm_harness._native`` (built from crates/python)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]
_States = npt.ArrayLike

STATE_COLUMNS: List[str]
"""Columns of a state row: x, y, phi, xd, yd, phid, xdd, ydd, phidd (m, rad, and rates)."""

class PkmError(ValueError):
    """A pkm-harness error: bad input (scenario file, field, state row, pose) or an unwritable
    output; the message names it, as the command line prints it."""

class Scenario:
    """A loaded scenario: mechanism, trajectory, sweep grid and settings."""

    @property
    def name(self) -> str:
        """The scenario's ``name``."""
    @property
    def path(self) -> str:
        """The file it was read from (a bundled scenario: ``scenarios/NAME.toml``)."""
    @property
    def paper_column(self) -> Optional[str]:
        """The paper's Table-2 column it stands for, if any."""
    @property
    def n_legs(self) -> int:
        """Number of legs."""
    @property
    def actuated(self) -> List[bool]:
        """Whether each leg is actuated (on its joint ``actuated_joints``)."""
    @property
    def leg_kinds(self) -> List[str]:
        """Each leg's joint string from the base to the platform: ``"RRR"``, ``"PRR"``,
        ``"RPR"`` or ``"RRP"``."""
    @property
    def actuated_joints(self) -> List[Optional[int]]:
        """Each leg's actuated joint (0-based from the base, the index into ``q``); ``None``
        for an unactuated leg."""
    @property
    def general(self) -> bool:
        """Whether the scenario takes the general path (a leg that is not a base-actuated RRR
        leg, or a guide that moves); there ``tau`` holds forces (N) for sliders."""
    @property
    def guided(self) -> List[int]:
        """Indices (0-based) of the legs on a linear guide: the columns of ``guide_force``."""
    @property
    def guide_offsets(self) -> List[float]:
        """The guide offsets δ (m), one per guide."""
    @property
    def accounting(self) -> str:
        """The primary energy accounting the scenario names."""
    def with_guide_offset(self, delta: float) -> "Scenario":
        """A copy with every guide at offset ``delta`` (m)."""
    def inverse_dynamics(self, states: _States) -> Dict[str, np.ndarray]:
        """Inverse dynamics (eq. 11-13) of an N×9 array of platform states.

        Legs of any kind: the fast path for base-actuated RRR legs, the general path otherwise
        (guides held at their offsets). Returns ``theta`` and ``theta_dot`` (N×legs: each leg's
        base joint coordinate q₁ and its rate, rad and rad/s, or m and m/s for a PRR carriage),
        ``tau`` (N×legs: the effort on each leg's actuated joint, N·m on a revolute, N on a
        slider, zero for unactuated legs; the minimum-norm split for redundant actuation),
        ``guide_force`` (N×guides, N: the force each guide holds along its direction), ``q``,
        ``q_dot``, ``q_ddot`` (N×legs×3: every joint coordinate as in the leg kind's table,
        RRR ``(θ, β − θ, φ − β)``, PRR ``(s, β, φ − β)``, RPR ``(θ, ρ, φ − θ)``, RRP
        ``(θ, φ − θ, s)``; rad or m and their rates) and ``actuated_rate`` (N×legs: the actuated
        joint's rate, so the actuators' power is ``(tau * actuated_rate).sum(axis=1)``).
        Raises ``PkmError`` naming the row of an unreachable, out-of-stroke or singular
        state."""
    def inverse_kinematics(self, states: _States) -> Dict[str, np.ndarray]:
        """Inverse kinematics of an N×3 array of poses (x, y, phi) or an N×9 array of states.

        Returns ``theta`` and ``beta`` (N×legs, rad: the angles of each leg's two bodies, the
        proximal and distal links, carriage and link, cylinder and rod, or link and block) and
        ``q`` (N×legs×3: the joint coordinates as ``inverse_dynamics`` gives them), and for N×9
        input also ``theta_dot``, ``beta_dot`` (rad/s), ``theta_ddot``, ``beta_ddot``
        (rad/s²), ``q_dot`` and ``q_ddot``."""
    def jacobian(self, states: _States) -> Dict[str, np.ndarray]:
        """The Jacobian relation A ẋ = B θ̇ (eq. 11-12) at the pose of every row (N×3 or N×9).

        Returns ``inverse_jacobian`` (N×legs×3: θ̇ = J⁻¹ ẋ), ``a`` (N×legs×3) and ``b``
        (N×legs, the diagonal of B). RRR legs actuated at their base only: another leg raises
        ``PkmError`` naming it (use ``inverse_kinematics``' ``q_dot`` for legs of any kind)."""
    def trajectory(self, phi_deg: Optional[float] = None) -> Dict[str, Any]:
        """The trajectory's samples (at orientation ``phi_deg`` when given): ``time`` (N, s),
        ``states`` (N×9), ``segment`` (N, int), ``boundary`` (N, bool), ``dt`` (s)."""
    def energy(
        self, phi_deg: Optional[float] = None, delta: Optional[float] = None
    ) -> Dict[str, Any]:
        """Energy (eq. 14-16) along the trajectory (on the general path when the scenario takes
        it) under every accounting
        (``energy_net_j``, ``energy_absolute_j``, ``energy_no_regeneration_j``,
        ``energy_shared_bus_j``), with peaks, positive work per leg, kinetic and potential
        energy at both ends."""
    def sweep(self) -> List[Dict[str, Any]]:
        """The scenario's Table-2 sweep as records (the columns of ``cargo xtask energy``)."""
    def to_mjcf(self, pose: Optional[Tuple[float, float, float]] = None) -> str:
        """The mechanism as MJCF text at ``pose = (x, y, phi_deg)`` (default: the start of the
        trajectory). Planar; every leg kind (hinges and limited slides, one motor on each leg's
        actuated joint); legs closed by ``connect`` equalities; contacts off. A leg actuated at
        the joint its closure stands for raises ``PkmError`` naming the leg."""
    def export_mjcf(
        self, path: _Path, pose: Optional[Tuple[float, float, float]] = None
    ) -> str:
        """Writes ``to_mjcf(pose)`` to ``path``; returns the path."""

def load(source: _Path) -> Scenario:
    """Loads a scenario: a path to a TOML file, or a bundled name (``"3rrr"``, ``"3prr"``,
    ``"3rpr"``, ``"4rrr"``, ``"prrr_2rrr"``; ``scenarios/NAME.toml`` in the working directory takes precedence)."""

def bundled() -> List[str]:
    """The names of the bundled scenarios."""

def sweep(scenarios: Optional[Sequence[_Path]] = None) -> List[Dict[str, Any]]:
    """The Table-2 sweep of the scenarios (paths or bundled names; default all bundled) as
    records, one per (scenario, φ, δ): ``pandas.DataFrame(sweep())``."""

def validate(
    scenarios: Optional[Sequence[_Path]] = None,
    out: _Path = "reports",
    paper_table: _Path = "data/paper_table2.csv",
    fitted: Optional[Sequence[_Path]] = None,
    full: bool = False,
    write: bool = True,
) -> Dict[str, Any]:
    """Runs every check as ``cargo xtask validate`` does (paths relative to the working
    directory: run it from the repository root). Returns ``passed``, ``checks`` (records:
    scenario, check, kind, value, tolerance, unit, verdict, passed, detail), ``report`` (the
    path of the report's README.md) and ``written`` (the files written)."""

def time_inverse_dynamics(
    scenario: Scenario, states: _States, repeats: int = 1, outputs: bool = False
) -> float:
    """Seconds spent in Rust on every row, ``repeats`` times: the library's per-sample inverse
    dynamics writing nothing out, or with ``outputs=True`` the batch kernel behind
    ``Scenario.inverse_dynamics`` (angles and all outputs, no Python objects). The references
    of the batch benchmark."""
