"""The numpy-facing model: one object per (parameters, mode), batched evaluation.

Every method accepts one sample, shape (n,), or a batch, shape (N, n), and returns
the matching shape (leading N dropped for a single sample). Inputs are checked:
non-finite values, masked arrays and anything but real numbers raise
:class:`~rpm_casadi.errors.InputError`, a pose out of reach raises
:class:`~rpm_casadi.errors.WorkspaceError` naming the limb and the shortfall in metres, a
pose outside the mechanism's range limits (slider strokes, d4, joint angles, z > z_min; see
:mod:`rpm_casadi.description.workspace`) or with an angle coordinate outside [-pi, pi] (angles
are never wrapped) one naming the limit.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..backend import (
    MIN_PROJECTION,
    SingleSample,
    compiled_loaded,
    fk_batch,
    kinematics_function,
    link3_projection,
    wants_compiled,
    within_reach,
)
from ..description.modes import OPERATION_MODES, Mode, get_mode
from ..description.parameters import DEFAULT_PARAMETERS, Parameters
from ..description.workspace import check_limits
from ..distribution.force_split import SplitLike, as_split
from ..errors import InputError, RpmError, WorkspaceError
from ..model.batch import FixedInputFunction, as_batch, evaluate
from ..model.dynamics import Symbolic, model_functions, symbolic_model
from ..model.forward_dynamics import forward_dynamics
from ..model.forward_kinematics import DEFAULT_FK_ITER, DEFAULT_FK_TOL, forward_kinematics
from .distribute import distribute_state
from .drive_bounds import distribute_with_drives
from .result import ForceDistribution
from .state import KinematicState

__all__ = ["Mechanism", "KinematicState"]

#: The coordinates that are angles [rad]; they must lie in [-pi, pi].
_ANGLES = ("theta", "phi")
#: The fewest Gauss-Newton iterations (``max_iter``) for which fk takes the fast path: the general path
#: then converges wherever the fixed steps of ``rpm_fk_<m>`` pass the screen (else the general path decides).
_FK_FAST_ITER = 20
#: The default split (``split=None``), resolved once.
_PINV = as_split(None)


def _mode(mode: object) -> Mode:
    """The Mode ``mode`` names; the error lists the operation modes first."""
    try:
        return get_mode(mode)  # type: ignore[arg-type]
    except InputError:
        raise InputError(f"unknown mode {mode!r}; the operation modes are {' and '.join(OPERATION_MODES)}") from None


class Mechanism:
    """The 2PRU-PUU mechanism in one mode.

    Parameters
    ----------
    mode : str or Mode
        An operation mode, ``"1R2T"`` (q = theta, x, z [rad, m, m]) or ``"2R1T"``
        (q = theta, phi, z [rad, rad, m]), any letter case; or ``"4DOF"`` (q = theta, phi,
        x, z), the base coordinates of the switch configuration, for kinematics and dynamics
        (the redundant force split needs an operation mode: ``J`` is then square).
    params : Parameters, optional
        Geometry and inertia; default :data:`DEFAULT_PARAMETERS`.
    compiled : bool, optional
        Evaluate batches (:meth:`state`, :meth:`distribute`, and in the operation modes
        :meth:`ik`, :meth:`jacobian`, :meth:`inverse_dynamics`, each one evaluation of the
        kinematics) with the compiled C core
        (built once per parameter set into the user cache, see
        :mod:`rpm_casadi.backend`). Default: on unless ``RPM_CASADI_COMPILE=0``;
        without a C compiler it falls back to the SX virtual machine and warns once.

    The CasADi graphs are built on first use and cached per (parameters, mode), so
    creating many Mechanism objects is cheap. One-sample calls of ``ik``, ``jacobian``,
    ``inverse_dynamics``, ``forces`` (pinv) and ``fk`` run on buffers bound once
    (:class:`~rpm_casadi.backend.SingleSample`: no environment read, no Python loop), with the
    results and errors of a batch (of the general path for ``fk``).

    Examples
    --------
    >>> m = Mechanism("1R2T")
    >>> m.ik([0.1, -0.02, 0.25]).shape
    (4,)
    """

    def __init__(self, mode: str | Mode = "1R2T", params: Parameters | None = None, *,
                 compiled: bool | None = None) -> None:
        self.mode: Mode = _mode(mode)
        self.compiled = compiled
        if params is None:
            params = DEFAULT_PARAMETERS
        if not isinstance(params, Parameters):
            raise InputError(f"params must be a Parameters object, got {type(params).__name__}")
        self.params: Parameters = params
        self._fn = model_functions(params, self.mode.name)
        #: The one-sample fast path (None: 4DOF, which has none).
        self._fast = (SingleSample(params, self.mode.name, compiled=compiled)
                      if self.mode.name in OPERATION_MODES else None)

    def __repr__(self) -> str:
        return f"Mechanism(mode={self.mode.name!r})"

    @property
    def _angles(self) -> tuple[int, ...]:
        """Indices of the angle coordinates of q."""
        return tuple(i for i, c in enumerate(self.mode.coordinates) if c in _ANGLES)

    def uses_compiled(self) -> bool:
        """Whether batches run on the compiled C core now, without compiling or loading anything.

        True when the compiled core is wanted (``compiled``, else the environment) and its
        library is already loaded in this process (by an earlier batch call or by
        :meth:`load_compiled`); False before that, or on the SX virtual machine.
        """
        return compiled_loaded(self.params, self.mode.name, self.compiled)

    def load_compiled(self) -> bool:
        """Load the compiled core now (compiling it once into the cache if needed); whether batches use it.

        False when the compiled core is not wanted, for ``4DOF``, or without a C compiler.
        """
        if self.mode.name in OPERATION_MODES and wants_compiled(self.compiled):
            kinematics_function(self.params, self.mode.name, True, self.compiled)
        return self.uses_compiled()

    def _batch_function(self, base: bool) -> ca.Function | FixedInputFunction:
        """The kinematics Function for batches (compiled or SX, see :mod:`rpm_casadi.backend`)."""
        return kinematics_function(self.params, self.mode.name, base, self.compiled)

    @property
    def dof(self) -> int:
        """Number of generalised coordinates n."""
        return self.mode.dof

    @property
    def symbolic(self) -> Symbolic:
        """The CasADi SX expressions (q, qd, qdd, d, J, K, M, Cqd, G, tau, T, U)."""
        return symbolic_model(self.params, self.mode.name)

    @property
    def functions(self) -> dict[str, ca.Function]:
        """The cached CasADi Functions (see :func:`rpm_casadi.model.model_functions`)."""
        return self._fn

    # -- input handling ----------------------------------------------------------------
    def _q(self, q: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        arr, single = as_batch(q, self.dof, "q")
        self._check_reach(arr, single)
        return arr, single

    def _qv(self, name: str, value: ArrayLike, n: int, *, repeat: bool = True) -> NDArray[np.float64]:
        """``value`` as (n, dof), or (1, dof) for one sample with ``repeat=False``."""
        arr, _ = as_batch(value, self.dof, name)
        if arr.shape[0] != n:
            if arr.shape[0] == 1:
                return np.repeat(arr, n, axis=0) if repeat else arr
            raise InputError(f"{name} has {arr.shape[0]} samples, q has {n}")
        return arr

    def check_reach(self, q: ArrayLike) -> None:
        """Raise :class:`WorkspaceError` if any pose in ``q`` (n,) or (N, n) is out of reach or limits.

        Reach first (``limit = "reach"``, naming the limb and the shortfall), then the range
        limits of the parameters (``limit`` names the quantity, e.g. ``"d1"`` or ``"z"``, or the
        angle coordinate ``"theta"``/``"phi"`` outside [-pi, pi]).
        """
        self._check_reach(*as_batch(q, self.dof, "q"))

    def _check_reach(self, arr: NDArray[np.float64], single: bool) -> None:
        """The full diagnosis of reach (the model's ``reach`` graph: limb and shortfall), then the limits."""
        rad, reach = evaluate(self._fn["reach"], len(arr), arr)
        if not np.all(np.isfinite(rad)):
            i = int(np.argwhere(~np.isfinite(rad))[0, 0])
            raise InputError(f"pose {arr[i].tolist()} is not a valid {self.mode.name} pose")
        bad = rad < 0
        if bad.any():
            i = int(np.argmax(bad.any(axis=1)))
            limb = int(np.argmin(rad[i])) + 1
            short = float(reach[i, limb - 1] - self.params.L)
            where = "" if single else f" at sample {i}"
            pose = self._pose_text(arr[i])
            raise WorkspaceError(
                f"pose ({pose}){where} is out of reach of limb {limb}: link {limb} would have to "
                f"span {reach[i, limb - 1]:.6g} m but is only L = {self.params.L:.6g} m long "
                f"(short by {short:.6g} m)",
                limb=limb, shortfall=short, index=None if single else i,
            )
        proj = reach[:, 2]  # length of link 3's projection on the x-z plane [m]
        if np.any(proj < MIN_PROJECTION):
            i = int(np.argmax(proj < MIN_PROJECTION))
            where = "" if single else f" at sample {i}"
            raise WorkspaceError(
                f"pose ({self._pose_text(arr[i])}){where} is out of reach of limb 3: link 3 is parallel to y, "
                "so the rotary input d4 (the angle of its projection on the x-z plane) is undefined",
                limb=3, shortfall=0.0, index=None if single else i,
            )
        self._check_limits(arr, single)

    def _pose_text(self, q: NDArray[np.float64]) -> str:
        return ", ".join(f"{c}={v:.6g}" for c, v in zip(self.mode.coordinates, q, strict=True))

    def _check_angles(self, arr: NDArray[np.float64], single: bool) -> None:
        """Angle coordinates in [-pi, pi]: a rotation by a full turn is a different joint state, never wrapped."""
        for j in self._angles:
            bad = np.abs(arr[:, j]) > math.pi
            if bad.any():
                i = int(np.argmax(bad))
                name, value = self.mode.coordinates[j], float(arr[i, j])
                where = "" if single else f" at sample {i}"
                bound = math.copysign(math.pi, value)
                raise WorkspaceError(
                    f"pose ({self._pose_text(arr[i])}){where} breaks the limit of {name}: {name} = {value:.6g} rad "
                    f"({math.degrees(value):.6g} deg) is outside [-180, 180] deg; angles are not wrapped",
                    limb=None, shortfall=abs(value) - math.pi, limit=name, value=value, bound=bound,
                    index=None if single else i)

    def _check_limits(self, arr: NDArray[np.float64], single: bool, values: NDArray[np.float64] | None = None) -> None:
        """The range limits of the parameters at poses within reach (the one check of every entry point)."""
        self._check_angles(arr, single)
        if values is None:
            values = evaluate(self._fn["limits"], len(arr), arr)[0]
        check_limits(self.params, values, arr, self.mode.coordinates, single=single)

    @staticmethod
    def _out(arr: NDArray[np.float64], single: bool) -> NDArray[np.float64]:
        return arr[0] if single else arr

    # -- kinematics --------------------------------------------------------------------
    def to_q4(self, q: ArrayLike) -> NDArray[np.float64]:
        """Base coordinates (theta, phi, x, z): shape (4,) or (N, 4) [rad, rad, m, m]."""
        arr, single = as_batch(q, self.dof, "q")
        return self._out(evaluate(self._fn["q4"], len(arr), arr)[0], single)

    def ik(self, q: ArrayLike) -> NDArray[np.float64]:
        """Actuator values d = (d1, d2, d3, d4): shape (4,) or (N, 4) [m, m, m, rad]."""
        fast = self._fast
        if fast is not None:
            return r if (r := fast.ik(q)) is not None else self._kinematics(q).d
        arr, single = self._q(q)
        return self._out(evaluate(self._fn["ik"], len(arr), arr)[0], single)

    def fk(self, d: ArrayLike, guess: ArrayLike | None = None, *, tol: float = DEFAULT_FK_TOL,
           max_iter: int = DEFAULT_FK_ITER) -> NDArray[np.float64]:
        """Pose q (n,) or (N, n) [rad, m] from actuator values d (4,) or (N, 4) [m, m, m, rad].

        See :func:`~rpm_casadi.model.forward_kinematics` for ``guess`` (n,) or (N, n), ``tol``
        [m or rad], ``max_iter``, the result and the errors. In the operation modes the fixed
        Gauss-Newton steps of the exported ``rpm_fk_<m>`` (compiled with the core) run first, on
        buffers bound once for one sample; their result is returned where it passes every check of
        the general path with a margin (:func:`~rpm_casadi.backend.screen.fk_screen_function`),
        and the general path decides the other samples and raises the errors.
        """
        fast = self._fast
        if (fast is None or type(tol) is not float or not 0.0 < tol < math.inf
                or type(max_iter) is not int or max_iter < _FK_FAST_ITER):
            return forward_kinematics(self, d, guess, tol=tol, max_iter=max_iter)
        if (q := fast.fk(d, guess, tol)) is not None:
            return q
        if np.ndim(d) != 2:
            return forward_kinematics(self, d, guess, tol=tol, max_iter=max_iter)
        try:
            D, _ = as_batch(d, 4, "d")
            G = None if guess is None else as_batch(guess, self.dof, "guess")[0]
        except InputError:  # the general path raises its error
            return forward_kinematics(self, d, guess, tol=tol, max_iter=max_iter)
        if G is not None and len(G) not in (1, len(D)):  # (as well)
            return forward_kinematics(self, d, guess, tol=tol, max_iter=max_iter)
        Q, ok = fk_batch(self.params, self.mode.name, D, guess=G, tol=tol, compiled=self.compiled)
        if ok.all():
            return Q
        bad = ~ok
        try:
            Q[bad] = forward_kinematics(self, D[bad], G if G is None or len(G) == 1 else G[bad], tol=tol,
                                        max_iter=max_iter)
        except RpmError:  # the whole batch again, for the error the general path gives it (sample index)
            return forward_kinematics(self, d, guess, tol=tol, max_iter=max_iter)
        return Q

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Actuator Jacobian J = dd/dq: shape (4, n) or (N, 4, n)."""
        fast = self._fast
        if fast is not None:
            return r if (r := fast.jacobian(q)) is not None else self._kinematics(q).J
        arr, single = self._q(q)
        return self._out(evaluate(self._fn["jacobian"], len(arr), arr)[0], single)

    def twist_map(self, q: ArrayLike) -> NDArray[np.float64]:
        """Platform twist map K: (omega, v) = K qd, shape (6, n) or (N, 6, n).

        Rows 0-2: angular velocity of the platform [rad/s] in the base frame;
        rows 3-5: velocity of o' [m/s].
        """
        arr, single = self._q(q)
        return self._out(evaluate(self._fn["twist"], len(arr), arr)[0], single)

    # -- dynamics ----------------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> NDArray[np.float64]:
        """Mass matrix M(q): shape (n, n) or (N, n, n), symmetric positive definite.

        Units follow the coordinates: kg for length-length entries, kg m for
        angle-length, kg m^2 for angle-angle.
        """
        arr, single = self._q(q)
        return self._out(evaluate(self._fn["mass"], len(arr), arr)[0], single)

    def coriolis(self, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
        """Velocity term C(q, qd) qd: shape (n,) or (N, n) [N m for angles, N for lengths]."""
        arr, single = self._q(q)
        v = self._qv("qd", qd, len(arr))
        return self._out(evaluate(self._fn["coriolis"], len(arr), arr, v)[0], single)

    def gravity(self, q: ArrayLike) -> NDArray[np.float64]:
        """Gravity term G(q) = dU/dq: shape (n,) or (N, n) [N m for angles, N for lengths]."""
        arr, single = self._q(q)
        return self._out(evaluate(self._fn["gravity"], len(arr), arr)[0], single)

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> NDArray[np.float64]:
        """tau = M qdd + C qd + G in the mode's coordinates: shape (n,) or (N, n).

        q [rad, m], qd [rad/s, m/s], qdd [rad/s^2, m/s^2]; tau [N m for angles, N for lengths].
        """
        fast = self._fast
        if fast is not None:
            return r if (r := fast.inverse_dynamics(q, qd, qdd)) is not None else self.state(q, qd, qdd, base=False).tau
        arr, single = self._q(q)
        v, a = self._qv("qd", qd, len(arr)), self._qv("qdd", qdd, len(arr))
        return self._out(evaluate(self._fn["inverse_dynamics"], len(arr), arr, v, a)[0], single)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, F: ArrayLike) -> NDArray[np.float64]:
        """qdd = M^-1 (J^T F - C qd - G): see :func:`~rpm_casadi.model.forward_dynamics.forward_dynamics`."""
        return forward_dynamics(self, q, qd, F)

    def energy(self, q: ArrayLike, qd: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Kinetic and potential energy (T, U) [J]: scalars or shape (N,) each."""
        arr, single = self._q(q)
        v = self._qv("qd", qd, len(arr))
        T, U = evaluate(self._fn["energy"], len(arr), arr, v)
        return (T[0], U[0]) if single else (T, U)

    def _kinematics(self, q: ArrayLike) -> KinematicState:
        """:meth:`state` at rest without the base quantities (for d and J): one evaluation of the kinematics."""
        rest = np.zeros(self.dof)
        return self.state(q, rest, rest, base=False)

    def state(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, base: bool = True) -> KinematicState:
        """q4, d, J and tau (and with ``base`` J4, tau4, grad_g) in one CasADi call.

        Parameters
        ----------
        q, qd, qdd : array, shape (n,) or (N, n)
            Pose [rad, m], velocity [rad/s, m/s] and acceleration [rad/s^2, m/s^2].
        base : bool
            Also compute the motion's forces in the four base coordinates, which the
            zero-reaction split and the joint reaction need (about 30 % more work).

        Returns
        -------
        KinematicState
            Fields with a leading N; for one sample (q of shape (n,)) without it.
        """
        arr, single = as_batch(q, self.dof, "q")
        n = len(arr)
        v, a = self._qv("qd", qd, n, repeat=False), self._qv("qdd", qdd, n, repeat=False)
        # a velocity or acceleration of one sample is a shared input of the evaluation, not repeated
        shared = tuple(i for i, x in ((1, v), (2, a)) if len(x) != n)
        out = evaluate(self._batch_function(base), n, arr, *(x[0] if len(x) != n else x for x in (v, a)),
                       shared=shared)
        rad, q4, d, J, tau = out[:5]
        # The reach screen (J and tau carry any NaN of the graph: a radicand at 0 or link 3 along y);
        # where it fails, the full check names the limb.
        proj = link3_projection(q4.T, a=self.params.a)
        if not (within_reach(float(rad.min()), float(proj.min()))
                and np.isfinite(J).all() and np.isfinite(tau).all()):
            self._check_reach(arr, single)
            i = int(np.argmax(~(np.isfinite(J.reshape(n, -1)).all(axis=1) & np.isfinite(tau).all(axis=1))))
            where = "" if single else f" (sample {i})"
            raise InputError(f"the model is not finite at pose {arr[i].tolist()}{where}")
        self._check_limits(arr, single, out[-1])
        extra = dict(J4=out[5], tau4=out[6], grad_g=out[7]) if base else {}
        st = KinematicState(q4=q4, d=d, J=J, tau=tau, **extra)
        return st.sample(0) if single else st

    def distribute(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, split: SplitLike = None) -> ForceDistribution:
        """Inverse dynamics and force distribution in one call.

        Parameters
        ----------
        q, qd, qdd : array, shape (n,) or (N, n)
            Pose [rad, m], velocity [rad/s, m/s] and acceleration [rad/s^2, m/s^2].
        split : ForceSplit or str, optional
            How to split (see :class:`~rpm_casadi.ForceSplit`); a method name for short;
            default ``pinv``.

        Returns
        -------
        ForceDistribution
            F (N, 4) [N, N, N, N m] and the per-sample fields; for a single sample (q of
            shape (n,)) the leading N is dropped from every per-sample field.
        """
        sp = as_split(split)
        st = self.state(q, qd, qdd)
        if sp.drives is None:
            return distribute_state(st, split=sp, compiled=self.compiled)
        # With drives the bounded methods bound the motor torques: the force box of each sample (issue 20).
        single = np.ndim(st.J) == 2
        Q, V, A = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, qd, qdd))
        dist = distribute_with_drives(self, st, sp, q=Q, qd=V, qdd=A, compiled=self.compiled)
        return dist.first() if single else dist

    def forces(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, split: SplitLike = None) -> NDArray[np.float64]:
        """Actuator forces, by default by the closed-form split (Eq. 35): ``distribute(...).F``.

        Parameters
        ----------
        q, qd, qdd : array, shape (n,) or (N, n)
            Pose [rad, m], velocity [rad/s, m/s] and acceleration [rad/s^2, m/s^2].
        split : ForceSplit or str, optional
            How to split (see :class:`~rpm_casadi.ForceSplit`); default ``pinv``.

        Returns
        -------
        F : array, shape (4,) or (N, 4) [N, N, N, N m]
            Positive along increasing d_i.

        One sample with ``pinv`` runs on buffers bound once (see :class:`~rpm_casadi.backend.SingleSample`):
        a few microseconds on the compiled core, with the same result and errors as a batch.
        """
        sp = _PINV if split is None else as_split(split)
        fast = self._fast
        if fast is not None and sp.method == "pinv" and (F := fast.pinv_forces(q, qd, qdd, sp)) is not None:
            return F
        return self.distribute(q, qd, qdd, split=sp).F
