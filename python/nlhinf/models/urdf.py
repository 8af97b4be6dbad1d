"""Arms from URDF files: :class:`UrdfArm`, the rigid-body dynamics of any fixed-base serial or
tree-shaped arm computed by Pinocchio in the C++ core (``cpp/include/nlhinf/arm/pinocchio.hpp``).

M(q) comes from the composite rigid-body algorithm (CRBA), C(q, q̇) from Pinocchio's Coriolis
matrix (Ṁ − 2C skew-symmetric), C(q, q̇)q̇ + G(q) from its recursive Newton–Euler pass, G(q)
and ∂G/∂q from the generalized gravity and its derivatives, U(q) from the potential energy.

This is the optional part of nlhinf (the module ``nlhinf._urdf``, built with Pinocchio); the
paper's hand-written :class:`~nlhinf.TwoLinkArm` needs none of it. Asking for a URDF arm
without it raises :class:`UrdfSupportError` saying how to install it.
"""

from __future__ import annotations

import importlib
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .. import _validate as check
from .._files import regular_file_fault
from ..errors import ParameterError
from ..errors import short_repr as _short
from ._core_model import CoreArm

#: How to get the optional URDF part, for error messages.
INSTALL_HINT = (
    "install Pinocchio and rebuild nlhinf with its URDF part: in a checkout run `bash scripts/bootstrap.sh urdf` "
    '(or `pip install pin "cmeel-urdfdom[build]" scikit-build-core pybind11 cmake ninja` and then '
    '`pip install --no-build-isolation -C cmake.define.NLHINF_PINOCCHIO=ON ".[urdf]"`)'
)

#: Prefix of a path inside the example-robot-data package (``pip install example-robot-data``).
EXAMPLE_PREFIX = "example-robot-data:"
#: Largest URDF file read (the robots of example-robot-data are 10-100 kB; meshes are separate files).
MAX_URDF_BYTES = 50_000_000
#: Short names of example-robot-data's arms used in the docs and tests.
EXAMPLE_ROBOTS = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}
#: The Panda's fingers: locked by :meth:`UrdfArm.example` for the 7-joint arm.
PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")


class UrdfSupportError(ImportError):
    """A URDF arm was asked for, but this nlhinf was built without its Pinocchio part."""


def urdf_module():
    """The module ``nlhinf._urdf``, or :class:`UrdfSupportError` saying how to install it."""
    try:
        return importlib.import_module("nlhinf._urdf")
    except ImportError as exc:
        reason = str(exc)
        missing = isinstance(exc, ModuleNotFoundError) and exc.name == "nlhinf._urdf"
        raise UrdfSupportError(
            "URDF arms need nlhinf's optional Pinocchio part (the module nlhinf._urdf), which "
            + ("this installation was built without" if missing else f"cannot be loaded here ({_short(reason)})")
            + f": {INSTALL_HINT}."
        ) from None


def example_robot_path(name_or_path: str) -> str:
    """The file of a robot of the example-robot-data package: a short name ("ur5", "panda") or a
    path under its ``robots/`` folder (``"ur_description/urdf/ur5_robot.urdf"``)."""
    from importlib.metadata import PackageNotFoundError, distribution

    rel = EXAMPLE_ROBOTS.get(name_or_path, name_or_path)
    try:
        root = Path(str(distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots")))
    except PackageNotFoundError:
        raise UrdfSupportError(
            f"path={EXAMPLE_PREFIX}{name_or_path}: the example robots come from the package "
            "example-robot-data, which is not installed: pip install example-robot-data"
        ) from None
    target = root / rel
    if not target.is_file():
        raise ParameterError(
            "path",
            f"{EXAMPLE_PREFIX}{name_or_path}",
            f"no such file in example-robot-data ({root}); short names: {', '.join(EXAMPLE_ROBOTS)}",
        )
    return str(target)


def resolve_urdf_path(path, base_dir=None) -> str:
    """An absolute path from a path (relative to ``base_dir``, default the working folder) or an
    ``example-robot-data:`` name."""
    if isinstance(path, Path):
        path = str(path)
    if not isinstance(path, str):
        raise TypeError(
            f"path={_short(path)}: must be a str or os.PathLike naming a URDF file, got {type(path).__name__}"
        )
    if path.startswith(EXAMPLE_PREFIX):
        return example_robot_path(path[len(EXAMPLE_PREFIX) :])
    p = Path(os.path.expanduser(path))
    if not p.is_absolute():
        p = Path(base_dir or os.getcwd()) / p
    if not p.exists():
        raise ParameterError("path", Path(path), "no such file")
    if p.is_dir():
        raise ParameterError("path", Path(path), "is a directory, not a URDF file")
    fault = regular_file_fault(p, "URDF file", MAX_URDF_BYTES)  # Pinocchio opens it: a FIFO would block
    if fault is not None:
        raise ParameterError("path", Path(path), fault)
    return str(p.resolve())


def _locked_pairs(locked) -> tuple:
    if locked is None:
        return ()
    items = locked.items() if isinstance(locked, dict) else locked
    if isinstance(items, (str, bytes)):
        raise TypeError("locked: must be a dict {joint name: position} or a list of (name, position) pairs")
    out = []
    for i, item in enumerate(items):
        if isinstance(item, (str, bytes)) or not hasattr(item, "__len__") or len(item) != 2:
            raise TypeError(f"locked[{i}]: must be a (joint name, position) pair")
        name, value = item
        if not isinstance(name, str):
            raise TypeError(f"locked[{i}]: the joint name must be a str, got {type(name).__name__}")
        out.append((name, check.real_scalar(value, f"locked[{name}]")))
    return tuple(out)


@dataclass(frozen=True)
class UrdfArm(CoreArm):
    """A fixed-base arm read from a URDF file, with Pinocchio's dynamics (needs ``nlhinf._urdf``).

    The arm's joints are the file's revolute, continuous and prismatic joints (or those named
    in ``joints``), in the file's kinematic order; every other joint is locked — at its entry of
    ``locked``, or at 0 (a multi-DoF joint at its neutral configuration). A continuous joint's
    coordinate is its angle.

    The URDF's ``<limit>`` tags give the defaults of the plant: ``effort`` the torque limit of a
    :class:`~nlhinf.Plant` made with this arm, ``lower``/``upper`` and ``velocity`` the bounds a
    simulation must stay within (:func:`nlhinf.simulate` raises :class:`~nlhinf.JointLimitError`
    when a run leaves them). ``<dynamics damping friction>`` is read but not used: friction is
    the plant's friction model (give it per joint).

    Parameters
    ----------
    path : str or os.PathLike
        The URDF file (relative to the working folder), or ``"example-robot-data:<name>"`` for a
        robot of the example-robot-data package (``ur5``, ``panda`` or a path under its robots/).
    joints : sequence of str, optional
        Names of the arm's joints, in the file's kinematic order. Default: every revolute,
        continuous and prismatic joint not in ``locked``.
    gravity_vector : (float, float, float)
        Gravity in the URDF's base frame [m/s²]; default (0, 0, −9.81) (``gravity=`` of
        :meth:`from_urdf`; the method :meth:`gravity` is G(q), as for every arm).
    locked : dict or sequence of (str, float), optional
        Positions [rad or m] at which joints are locked (e.g. the Panda's fingers), within the
        joints' limits.
    inertia_scale : sequence of float, optional
        One factor > 0 per arm joint multiplying the mass and rotational inertia of the body that
        joint moves (parameter variations, :meth:`nlhinf.Plant.varied`); default all 1.

    Raises
    ------
    UrdfSupportError
        nlhinf was built without its Pinocchio part (the message says how to install it).
    ParameterError
        A missing or unreadable file (``path``), an unknown or repeated joint name or one out of
        kinematic order (``joints``), a joint that is neither revolute, continuous nor prismatic
        and is not locked, a locked position outside the joint's limits (``locked[name]``), a
        body with no mass or inertia so that M(q) is singular (``arm``).
    TypeError
        An argument of the wrong type.

    Examples
    --------
    >>> import nlhinf
    >>> arm = nlhinf.UrdfArm.from_urdf("example-robot-data:panda",
    ...                                locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0})
    >>> arm.dof, arm.joint_names[0]
    (7, 'panda_joint1')
    """

    path: str
    joints: tuple | None = None
    gravity_vector: tuple = (0.0, 0.0, -9.81)
    locked: tuple = ()
    inertia_scale: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "path", resolve_urdf_path(self.path))
        joints = self.joints
        if joints is not None:
            if isinstance(joints, (str, bytes)) or not hasattr(joints, "__iter__"):
                raise TypeError(f"joints={_short(joints)}: must be a sequence of joint names (str)")
            joints = tuple(joints)
            for i, j in enumerate(joints):
                if not isinstance(j, str):
                    raise TypeError(f"joints[{i}]={_short(j)}: must be a joint name (str)")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "locked", _locked_pairs(self.locked))
        object.__setattr__(self, "gravity_vector", tuple(check.vector(self.gravity_vector, "gravity", 3).tolist()))
        if self.inertia_scale is not None:
            object.__setattr__(
                self, "inertia_scale", tuple(check.array(self.inertia_scale, "inertia_scale").ravel().tolist())
            )
        self._attach_core()
        core = self._core
        object.__setattr__(self, "joints", tuple(core.joint_names))
        if self.inertia_scale is not None and all(s == 1.0 for s in self.inertia_scale):
            object.__setattr__(self, "inertia_scale", None)

    def _make_core(self):
        return urdf_module().UrdfArm(
            path=self.path,
            joints=list(self.joints or ()),
            locked=list(self.locked),
            gravity=self.gravity_vector,
            inertia_scale=None if self.inertia_scale is None else np.array(self.inertia_scale),
        )

    @classmethod
    def from_urdf(cls, path, joints=None, gravity=(0.0, 0.0, -9.81), locked=None, inertia_scale=None) -> UrdfArm:
        """The arm of a URDF file; see the class for the arguments."""
        return cls(path, joints=joints, gravity_vector=gravity, locked=locked, inertia_scale=inertia_scale)

    @classmethod
    def example(cls, name: str, **kwargs) -> UrdfArm:
        """An arm of the example-robot-data package: ``"ur5"`` (6 joints) or ``"panda"`` (7 joints,
        the fingers locked at 0)."""
        if name == "panda":
            kwargs.setdefault("locked", {f: 0.0 for f in PANDA_FINGERS})
        return cls(EXAMPLE_PREFIX + name, **kwargs)

    @property
    def core_module(self):
        """The extension module that holds this arm's plants and controllers (``nlhinf._urdf``)."""
        return urdf_module()

    # --- facts of the model ------------------------------------------------------------------
    @property
    def dof(self) -> int:
        """Number of arm joints n."""
        return self._core.dof

    @property
    def joint_names(self) -> tuple:
        """The arm joints' names, in the order of q."""
        return self.joints or ()

    @property
    def lower_limit(self) -> np.ndarray:
        """URDF ``<limit lower>`` per joint [rad or m] (−inf for a continuous joint)."""
        return self._core.lower_limit

    @property
    def upper_limit(self) -> np.ndarray:
        """URDF ``<limit upper>`` per joint [rad or m] (+inf for a continuous joint)."""
        return self._core.upper_limit

    @property
    def effort_limit(self) -> np.ndarray:
        """URDF ``<limit effort>`` per joint [N m or N] (+inf where the file gives none)."""
        return self._core.effort_limit

    @property
    def velocity_limit(self) -> np.ndarray:
        """URDF ``<limit velocity>`` per joint [rad/s or m/s] (+inf where the file gives none)."""
        return self._core.velocity_limit

    @property
    def damping(self) -> np.ndarray:
        """URDF ``<dynamics damping>`` per joint (information only; not part of the dynamics)."""
        return self._core.damping

    @property
    def body_masses(self) -> np.ndarray:
        """Mass [kg] of the body each joint moves (its child link with the links fixed to it)."""
        return self._core.body_masses

    # --- parameter variations (Plant.coefficients / scaled) -----------------------------------
    def coefficients(self) -> dict[str, float]:
        """The arm's variable coefficients: one inertia scale per joint body (1 = as in the URDF)."""
        scale = self.inertia_scale or (1.0,) * self.dof
        return {f"arm.inertia_scale[{j}]": s for j, s in zip(self.joint_names, scale)}

    def with_coefficients(self, values: dict) -> UrdfArm:
        """This arm with the coefficients of :meth:`coefficients` set to ``values`` (by name)."""
        scale = tuple(float(values[f"arm.inertia_scale[{j}]"]) for j in self.joint_names)
        return replace(self, inertia_scale=scale)

    def __repr__(self) -> str:
        extra = "" if not self.locked else f", locked={dict(self.locked)}"
        return f"UrdfArm({Path(self.path).name!r}, joints={list(self.joint_names)}{extra})"


def finite_or_none(values) -> tuple | None:
    """A limit vector as a tuple, or None when no entry is finite."""
    values = tuple(float(v) for v in values)
    return values if any(math.isfinite(v) for v in values) else None
