"""The trajectory type: time, states, controls and the smoothed reference, as CSV (units in the header) or a dict."""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from ..model import State
from .rollout import Rollout, Termination
from .smoothing import SmoothReference, horizontal_distance, smooth_reference

__all__ = ["Trajectory", "trajectory_from_rollout"]

# column name -> (function of the trajectory, unit conversion); SI inside, degrees/rpm at this edge
_RAD2DEG = 180.0 / np.pi
_RADPS2RPM = 60.0 / (2.0 * np.pi)


@dataclass(frozen=True, kw_only=True)
class Trajectory:
    """A planned landing: rollout samples (t, x, u) and the smooth cubic-Hermite reference through them."""

    t: np.ndarray  # (n,) s
    x: np.ndarray  # (n, 6) SI state
    u: np.ndarray  # (n - 1, 2) rad, held over [t_i, t_{i+1})
    termination: Termination
    message: str
    reference: SmoothReference
    height: str = "reference"  # what z is the height of: the 3-DOF reference point, or the lowest "wheel"

    @property
    def touchdown(self) -> np.ndarray | None:
        """The final state if the run ended on the ground, else None."""
        return self.x[-1] if self.termination is Termination.TOUCHDOWN else None

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns with units in the names (controls repeated on the last row so all have n rows)."""
        u = np.vstack([self.u, self.u[-1:]]) if len(self.u) else np.full((len(self.t), 2), np.nan)
        pos = self.reference.position(self.t)
        vel = self.reference.velocity(self.t)
        acc = self.reference.acceleration(self.t)
        return {
            "t_s": self.t,
            "x_m": horizontal_distance(self.t, self.x),
            "z_m": self.x[:, State.Z],
            "vx_mps": self.x[:, State.VX],
            "vz_mps": self.x[:, State.VZ],
            "theta_deg": self.x[:, State.THETA] * _RAD2DEG,
            "q_degps": self.x[:, State.Q] * _RAD2DEG,
            "rotor_rpm": self.x[:, State.OMEGA] * _RADPS2RPM,
            "collective_deg": u[:, 0] * _RAD2DEG,
            "cyclic_deg": u[:, 1] * _RAD2DEG,
            "ref_x_m": pos[:, 0],
            "ref_z_m": pos[:, 1],
            "ref_vx_mps": vel[:, 0],
            "ref_vz_mps": vel[:, 1],
            "ref_ax_mps2": acc[:, 0],
            "ref_az_mps2": acc[:, 1],
        }

    def to_csv_text(self) -> str:
        cols = self.columns()
        buf = io.StringIO()
        buf.write(f"# autorot trajectory; termination: {self.termination.value}; {self.message}\n")
        np.savetxt(buf, np.column_stack(list(cols.values())), delimiter=",", header=",".join(cols), comments="",
                   fmt="%.9g")  # fmt: skip
        return buf.getvalue()

    def to_dict(self) -> dict:
        """JSON-ready: the columns as lists plus the termination."""
        return {"termination": self.termination.value, "message": self.message,
                "columns": {k: v.tolist() for k, v in self.columns().items()}}  # fmt: skip


def trajectory_from_rollout(r: Rollout, n_points: int = 20, height: str = "reference") -> Trajectory:
    """Attach the smooth reference (``n_points`` Hermite knots) to a rollout; ``height`` is the model's
    :class:`~autorot.model.ModelOptions` ``touchdown`` (what the state's z is the height of)."""
    return Trajectory(t=r.t, x=r.x, u=r.u, termination=r.termination, message=r.message,
                      reference=smooth_reference(r.t, r.x, n_points), height=height)  # fmt: skip
