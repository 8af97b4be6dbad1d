"""Exceptions of nlhinf.

Each one subclasses the builtin it refines, so ``except ValueError`` still catches a bad
argument and ``except ArithmeticError`` still catches a failed synthesis or a diverged run.
"""

from __future__ import annotations

import os


class ParameterError(ValueError):
    """An argument broke a rule: its shape, finiteness, sign or range.

    The message names the argument, its value and the rule.
    """

    def __init__(self, name: str, value, rule: str):
        self.name = name
        self.value = value
        self.rule = rule
        super().__init__(f"{name}={short_repr(value)}: {rule}")


class SynthesisError(ArithmeticError):
    """The H∞ synthesis has no valid answer for the requested data."""


class InfeasibleProblemError(SynthesisError):
    """No γ > 0 satisfies the conditions C1/C2: γ* = ∞.

    Attributes
    ----------
    modes : list of complex
        Eigenvalues of the uncontrollable (or undetectable) modes.
    """

    def __init__(self, message: str, modes=()):
        self.modes = list(modes)
        super().__init__(message)


class GammaTooSmallError(SynthesisError):
    """A design was asked for at a γ where C1 or C2 fails (γ ≤ γ*)."""

    def __init__(self, message: str, gamma: float, condition: str, gamma_star: float | None = None):
        self.gamma = gamma
        self.condition = condition
        self.gamma_star = gamma_star
        super().__init__(message)


class RegulatorTooFastError(SynthesisError):
    """A design's regulator has a mode too fast for its RK4 step at the controller period: its
    state would blow up in the first steps (typically a very small sensor-noise weight W_n).

    Attributes
    ----------
    speed : float
        Largest |λ| [1/s] of the regulator linearized at ξ = 0.
    period : float
        The controller period [s] checked.
    limit : float
        The largest accepted speed·period.
    """

    def __init__(self, message: str, speed: float, period: float, limit: float):
        self.speed = speed
        self.period = period
        self.limit = limit
        super().__init__(message)


class DivergenceError(ArithmeticError):
    """A simulation left the finite (or bounded) region; it was stopped.

    Attributes
    ----------
    time : float
        Time [s] of the first offending state.
    component : str
        Label of the first offending state component.
    last_state : numpy.ndarray
        The last state that was finite and within the bound.
    run : int
        In a batch (:func:`nlhinf.simulate_batch`): the index of the run that diverged.
    """

    run: int  # set by simulate_batch only (a bare annotation: no class attribute)

    def __init__(self, message: str, time: float, component: str, last_state):
        self.time = time
        self.component = component
        self.last_state = last_state
        super().__init__(message)


class ControllerFault(ArithmeticError):
    """A real-time controller step was refused or undone: the measurement was not finite or
    beyond the controller's ``state_bound``, or the step would have produced a non-finite torque
    or a state beyond the bound. The controller's state is what it was before the call, so the
    caller can stop the motors, reset the controller or try the next sample."""


class GammaRangeError(SynthesisError):
    """The conditions C1/C2 still fail at the top of the γ range that was searched.

    Attributes
    ----------
    gamma_range : tuple of float
        The (lower, upper) ends of the searched range.
    condition : str
        The condition that failed at the upper end ("C1" or "C2").
    history : list
        Every γ tried, as :class:`nlhinf.synthesis.GammaTrial` records.
    """

    def __init__(self, message: str, gamma_range, condition: str, history=()):
        self.gamma_range = tuple(gamma_range)
        self.condition = condition
        self.history = list(history)
        super().__init__(message)


class FileError(ValueError):
    """A file the package reads cannot be used: unreadable, not a regular file, too large, not
    UTF-8, not valid TOML/JSON, or a key of the wrong type or value. The message names the file
    (its path shortened in the middle, the name kept), the place (line and column, or
    ``[table] key``), the value and the rule. A ValueError, so ``except ValueError`` catches it.

    :class:`ScenarioError`, :class:`SpecError` and :class:`CampaignError` are its kinds,
    siblings: none is caught by an ``except`` for another.
    """


class ScenarioError(FileError):
    """A scenario file (or :class:`nlhinf.Scenario`) is malformed: the message names the key and
    what was expected."""


class SpecError(FileError):
    """A tuning spec (file or object), or a tuned-designs file, is malformed: the message names
    ``[table] key`` and what was expected."""


class CampaignError(FileError):
    """A campaign (file or object) is malformed, or its output folder cannot be used as asked:
    the message names ``[table] key`` (or the file) and what was expected."""


class Shown(str):
    """A value already written for a message (by the C++ core): shown as it is, not repr'd."""

    def __repr__(self) -> str:
        return str(self)


#: Longest path shown whole in a message; a longer one keeps its start and its file name.
PATH_SHOWN = 80
#: Longest file name shown whole in a message.
NAME_SHOWN = 100


def shown_path(path, limit: int = PATH_SHOWN) -> str:
    """A path for a message: quoted; if longer than ``limit``, shortened in the middle, keeping
    its start and its file name whole (a name itself over NAME_SHOWN characters keeps its own
    start and end)."""
    text = repr(str(path))
    if len(text) <= limit:
        return text
    name = repr(os.path.basename(str(path)))[1:-1]
    if len(name) > NAME_SHOWN:
        return text[:24] + "..." + name[:40] + "..." + name[-40:] + text[-1]
    return text[: max(24, limit - len(name) - 5)] + "..." + text[-len(name) - 2 :]


def short_repr(value) -> str:
    """repr(value), at most 80 characters: a message never echoes a huge value whole; a path
    (os.PathLike) is shortened in its middle, so its file name stays whole."""
    if isinstance(value, os.PathLike):
        return shown_path(value)
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - a broken __repr__ must not hide the real error
        text = f"<{type(value).__name__}>"
    return text if len(text) <= 80 else text[:77] + "..."
