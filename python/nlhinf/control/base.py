"""The Python face every controller shares: a real-time ``step(y, dt) -> τ`` backed by the C++
core, and what the simulator needs (the C++ object, the model it was built on).

A controller is output feedback from the measured absolute joint positions ``y = q + w0``. Its
C++ object (``controller._core``) is a model shared by copies and simulations plus its own state;
the first ``step`` after construction or :meth:`Controller.reset` starts it at that ``y`` (so a
derivative filter starts without a kick). ``step`` never returns a non-finite torque: a bad
measurement or a step that would leave the state bound raises
:class:`~nlhinf.ControllerFault` with the state left as it was.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..errors import ParameterError
from ..models.plant import Plant, core_classes


class Controller:
    """Base of the controllers (:class:`HinfRegulator`, :class:`PDGravity`).

    Attributes
    ----------
    model : Plant
        The plant model the controller was built on.
    """

    #: Weight ρ of z = [u; ρ e] when the controller comes from an H∞ design (None otherwise).
    rho: float | None = None

    def __init__(self, core, model: Plant):
        self._core = core
        self.model = model

    def step(self, y, dt) -> np.ndarray:
        """The torque τ to hold for ``dt``, then the state advanced by ``dt``.

        Parameters
        ----------
        y : array_like, shape (n,)
            Measured absolute joint position q + w0 [rad], held over the step.
        dt : float
            Controller period [s], > 0.

        Returns
        -------
        numpy.ndarray, shape (n,)
            The absolute joint torque [N m] to apply until the next sample.

        Raises
        ------
        ControllerFault
            y not finite or beyond ``state_bound``, or the step would give a non-finite torque
            or a state beyond ``state_bound``; the state is unchanged.
        ParameterError, TypeError
            y of the wrong shape or type, dt not > 0.
        """
        return self._core.step(y, dt)

    def reset(self, y0=None) -> None:
        """Back to the initial state, at ``y0`` now or at the next step's ``y`` (``y0=None``)."""
        self._core.reset(y0)

    def set_state(self, state) -> None:
        """Set the controller state (``state_size`` entries, see :attr:`state_labels`)."""
        self._core.set_state(state)

    def copy(self):
        """An independent controller: the same design, a copy of the current state."""
        twin = object.__new__(type(self))
        twin.__dict__.update(self.__dict__)
        twin._core = self._core.copy()
        return twin

    @property
    def state(self) -> np.ndarray:
        """The controller state."""
        return self._core.state

    @property
    def state_labels(self) -> list:
        """Names of the state components (e.g. ``xi_e1`` … for the H∞ regulator)."""
        return self._core.state_labels

    @property
    def state_bound(self) -> float:
        """Bound on |y| and on every state component checked by :meth:`step` (default 1e6)."""
        return self._core.state_bound

    @state_bound.setter
    def state_bound(self, value) -> None:
        self._core.state_bound = value

    @property
    def q_d(self) -> np.ndarray:
        """The set point [rad]."""
        return self._core.q_d

    @property
    def equilibrium_state(self) -> np.ndarray:
        """The state at rest at q_d on the nominal plant: filter states (``y_f``) at q_d, every
        other entry (ξ, I, ŝ) 0. A controller whose state holds other positions overrides it."""
        q_d = self.q_d
        return np.array([q_d[int(lab[3:]) - 1] if lab.startswith("y_f") else 0.0 for lab in self.state_labels])

    @property
    def equilibrium_torque(self) -> np.ndarray:
        """τ that holds q_d in the controller's model (G(q_d)); the recorded u is τ − this."""
        return self._core.equilibrium_torque


def core_class(model: Plant, role: str, *, with_friction: bool = True):
    """The C++ class of a controller for this model's arm (and friction), as the arm's module
    (nlhinf._core, or nlhinf._urdf for a URDF arm) lists it: no class name is built here.

    A controller built on the friction model (``with_friction``: ``"HinfRegulator"``,
    ``"FrictionObserverPD"``) is asked of the module's ``family(friction)``; a model without a
    friction state has none (the designs that carry a friction state need Dahl or LuGre: fit one
    to such a plant and design on it). The others (``"PDGravity"``, ``"PID"``, ``"ADRC"``) are
    asked of the module's ``baselines()``, as is the move-tracking wrapper (``"Tracking"``).
    """
    if with_friction:
        classes = core_classes(model.arm, model.friction)
        if role not in classes:
            raise ParameterError(
                "model.friction",
                type(model.friction).__name__,
                f"{role} needs a friction model with a state (Dahl, LuGre): design on a Dahl or LuGre model "
                "fitted to this plant",
            )
        return classes[role]
    from .. import _core

    module = getattr(model.arm, "core_module", None) or _core  # nlhinf._urdf for a URDF arm
    return module.baselines()[role]


# --- what the controllers' Python faces share --------------------------------------------------


def per_joint(value, name: str, n: int):
    """A scalar for every joint or an array of n (the core checks the values)."""
    if check.ndim(value) == 0 and not isinstance(value, (str, bytes)) and value is not None:
        return np.full(n, check.real_scalar(value, name))
    return value


def per_joint_limit(value, name: str, n: int):
    """Like per_joint for a limit-like argument: a scalar (inf allowed: no limit) for every joint
    or an array of n; the core checks the values (> 0, NaN refused)."""
    if isinstance(value, (float, np.floating)) and np.isinf(value):
        return np.full(n, float(value))
    return per_joint(value, name, n)


def plant_and_limit(model, torque_limit) -> tuple[int, np.ndarray]:
    """(n, the torque limit) of a controller's model: ``model`` must be a Plant; the limit
    defaults to the plant's."""
    if not isinstance(model, Plant):
        raise TypeError(f"model={model!r}: must be a Plant")
    n = model.dof
    return n, model.limits if torque_limit is None else per_joint_limit(torque_limit, "torque_limit", n)


def core_value(name: str, doc: str = "") -> property:
    """A read-only property: the C++ controller's own value of ``name`` (a gain, a limit)."""
    return property(lambda self: getattr(self._core, name), doc=doc or f"The controller's {name} (per joint).")
