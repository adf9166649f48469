"""The sizing table: each drive's peak and RMS torque and peak speed over a motion, against its ratings."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from .model import DriveOutputs, Drives, _check_drives

__all__ = ["DriveSizing", "SizingTable", "sizing"]


#: Ratios up to this pass (rounding: a time-optimal motion rides on the limits).
_TOL = 1.0 + 1e-9


@dataclass(frozen=True)
class DriveSizing:
    """One drive over a motion (motor side).

    peak_torque, t_peak : largest |tm| [N m] and its time [s]; rms_torque [N m]; peak_speed [rad/s];
    envelope_ratio : largest |tm| / envelope(|w|) over the samples (> 1: beyond the torque-speed limit);
    worst_index, worst_time : the sample of that largest ratio; passes : peak, RMS and speed all within;
    runs : peak and speed within (the RMS, a thermal rating, aside).
    """

    actuator: int
    peak_torque: float
    t_peak: float
    rms_torque: float
    peak_speed: float
    envelope_ratio: float
    rms_ratio: float
    speed_ratio: float
    worst_index: int
    worst_time: float

    @property
    def passes(self) -> bool:
        return self.runs and self.rms_ratio <= _TOL

    @property
    def runs(self) -> bool:
        """Within the peak torque-speed envelope and the speed limit (the RMS, thermal, rating aside)."""
        return self.envelope_ratio <= _TOL and self.speed_ratio <= _TOL


@dataclass(frozen=True)
class SizingTable:
    """The four :class:`DriveSizing` rows; ``str()`` renders the table."""

    rows: tuple[DriveSizing, ...]
    duration: float

    @property
    def passes(self) -> bool:
        return all(r.passes for r in self.rows)

    def __str__(self) -> str:
        head = (f"{'drive':>5} {'peak|tm| N m':>13} {'at t s':>9} {'/limit':>7} {'RMS tm N m':>11} {'/rated':>7} "
                f"{'peak|w| rad/s':>14} {'/max':>6} {'worst t s':>10} {'':>4}")
        lines = [f"drive sizing over {self.duration:.6g} s (ratios > 1 fail)", head]
        for r in self.rows:
            lines.append(f"{r.actuator:>5} {r.peak_torque:>13.4g} {r.t_peak:>9.4g} {r.envelope_ratio:>7.3f} "
                         f"{r.rms_torque:>11.4g} {r.rms_ratio:>7.3f} {r.peak_speed:>14.4g} {r.speed_ratio:>6.3f} "
                         f"{r.worst_time:>10.4g} {'pass' if r.passes else 'FAIL':>4}")
        lines.append("all drives pass" if self.passes else "some drive FAILS" + self._why())
        return "\n".join(lines)

    def _why(self) -> str:
        """What fails: the peak envelope and speed (the motion cannot run) or only the RMS (thermal rating)."""
        if all(r.runs for r in self.rows):
            return (": only the RMS torque, against the rated (continuous) torque: within the peak envelope, but "
                    "run back to back over this duration the motion would overheat it")
        return ": beyond the peak torque-speed envelope or the speed limit (the drive cannot run this motion)"


def sizing(drives: Drives, t: ArrayLike, out: DriveOutputs) -> SizingTable:
    """The sizing table of a sampled motion.

    Parameters
    ----------
    drives : Drives
    t : array, shape (N,) [s]          increasing sample times
    out : DriveOutputs                 :func:`~rpm_casadi.drives.drive_outputs` of the N samples

    The RMS torque is ``sqrt(integral tm^2 dt / T)`` by the trapezoidal rule over the samples;
    the envelope ratio is ``|tm| / envelope(|w|)`` (inf where the drive must give torque at or beyond
    its maximum speed).
    """
    dr = _check_drives(drives)
    ts = np.asarray(t, dtype=float).reshape(-1)
    w, tm = np.asarray(out.w, dtype=float), np.asarray(out.tm, dtype=float)
    if len(ts) < 2 or w.shape != (len(ts), 4) or tm.shape != w.shape:
        raise InputError(f"sizing needs at least two samples with t (N,) and w, tm (N, 4), got {ts.shape}, "
                         f"{w.shape}, {tm.shape}")
    if not np.all(np.isfinite(ts)) or np.any(np.diff(ts) <= 0):
        raise InputError("t must be finite and strictly increasing")
    T = float(ts[-1] - ts[0])
    rms = np.sqrt(np.trapezoid(tm * tm, ts, axis=0) / T)
    env = dr.envelope(w)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(np.abs(tm) == 0, 0.0, np.abs(tm) / env)
    rows = []
    for i in range(4):
        k = int(np.argmax(np.abs(tm[:, i])))
        kw = int(np.argmax(ratio[:, i]))
        rows.append(DriveSizing(
            actuator=i + 1, peak_torque=float(abs(tm[k, i])), t_peak=float(ts[k]), rms_torque=float(rms[i]),
            peak_speed=float(np.abs(w[:, i]).max()), envelope_ratio=float(ratio[kw, i]),
            rms_ratio=float(rms[i] / dr.rated[i]), speed_ratio=float(np.abs(w[:, i]).max() / dr.w_max[i]),
            worst_index=kw, worst_time=float(ts[kw])))
    return SizingTable(rows=tuple(rows), duration=T)


