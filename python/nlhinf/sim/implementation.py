"""Implementation effects of the sampled-data loop: one option set that every study takes.

A control claim holds for the loop as it runs (formulation §11): at its period, with its
computation delay, its encoder's resolution, its sensor noise and its timing jitter. These are
the fields of :class:`Implementation`, read in one place (:meth:`Implementation.from_table`) from
the ``[implementation]`` table of a scenario file, a tuning spec or a campaign spec, and passed to
:func:`nlhinf.simulate` / :func:`nlhinf.simulate_batch` (``implementation=``). They are applied in
one place, the C++ simulation loop (``cpp/include/nlhinf/sim/implementation.hpp``), with the
value rules of the core.

Semantics, at controller tick k (nominal time k·T, T = dt·control_every):

- **measurement** y_k = Q(q(t_k) + w0 + n_k): the sensor noise n_k ~ N(0, noise_rms²)
  (noise_rms ≤ π rad), white, independent per joint and tick, is added to the position first,
  then the encoder quantizes: Q(y) = round(y·(N/2π))·(2π/N), N = counts_per_rev, round half away
  from zero (a 2^18-count encoder's step is 2π/2^18 = 2.4e-5 rad). The controller's reset sees the same first
  measurement. ``counts_per_rev = 0``: no quantization.
- **delay** (``delay`` = d samples): the torque computed from y_k, clipped to the plant's limits,
  is applied on [t_{k+d}, t_{k+d+1}); on the first d intervals the actuator holds the
  controller's equilibrium torque τ_eq (u = 0). d = 1 is "one sample of computation delay": the
  torque computed at a tick goes out at the next one (formulation §11's extra delay state
  u_k ← u_{k−1}).
- **jitter** (J = ``jitter``, a fraction of T, 0 ≤ J < 1/2): tick k happens at
  t_k = k·T + δ_k, δ_0 = 0, δ_k uniform in [−J·T, J·T], independent per tick (late or early
  activations of a correct clock: no drift). The plant integrates each real interval
  T_k = t_{k+1} − t_k ∈ [(1 − 2J)T, (1 + 2J)T] in ``control_every`` steps of T_k/control_every;
  **the controller is told the nominal T** (a regulator is built for its period and refuses
  another, formulation §11). The result's ``t`` stays the nominal grid k·dt (every sample is
  within J·T of it); the real times are ``result.sample_time``.
- **seed**: the noise and the jitter are counter-based draws of (seed, tick, joint), so they do not
  change when another effect is switched on; a batch's run i uses ``seed + i`` (a campaign: the
  run's own seed).

The recorded ``u``/``tau`` are the applied torques; ``result.y`` holds the measurement the
controller received at the last tick.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from ..errors import ParameterError
from ..errors import short_repr as _short

#: The keys of an ``[implementation]`` table, with their meaning (the rules are the core's).
KEYS = {
    "delay": "computation delay [controller samples], an integer in [0, 64]",
    "counts_per_rev": "encoder counts per revolution: 0 (no quantization) or an integer in [2, 2^48]",
    "noise_rms": "[rad] rms of white Gaussian sensor noise, in [0, pi]",
    "jitter": "half-width of the uniform tick-time jitter, a fraction of the control period in [0, 0.5)",
    "seed": "seed of the noise and the jitter, an integer >= 0",
}


@dataclass(frozen=True)
class Implementation:
    """Implementation effects of the sampled-data loop (see the module docstring for the semantics).

    Parameters
    ----------
    delay : int
        Computation delay in controller samples, 0–64 (1: the torque computed at a tick is applied
        from the next tick).
    counts_per_rev : int
        Encoder counts per revolution (e.g. ``2**18``); 0: the measurement is not quantized.
    noise_rms : float
        [rad] rms of white Gaussian noise added to the measured position (before quantization),
        at most π (beyond half a revolution rms a measurement carries no position).
    jitter : float
        Half-width of the uniform jitter of each tick's time, as a fraction of the control
        period, in [0, 0.5). The plant integrates the real interval; the controller is told the
        nominal period.
    seed : int
        Seed of the noise and the jitter (≥ 0).

    Raises
    ------
    ParameterError
        A value breaks its rule; the name is ``implementation.<field>``.

    Examples
    --------
    >>> fx = Implementation(delay=1, counts_per_rev=2**18, noise_rms=1e-4)
    >>> fx.ideal
    False
    >>> Implementation().ideal
    True
    """

    delay: int = 0
    counts_per_rev: int = 0
    noise_rms: float = 0.0
    jitter: float = 0.0
    seed: int = 0

    def __post_init__(self):
        from .. import _core

        for f in fields(self):  # exact types: an int field takes no float, no field a bool
            value = getattr(self, f.name)
            integral = f.name in ("delay", "counts_per_rev", "seed")
            ok = isinstance(value, int) if integral else isinstance(value, (int, float)) and not isinstance(value, bool)
            if isinstance(value, bool) or not ok:
                raise ParameterError(
                    f"implementation.{f.name}",
                    value,
                    f"expected {'an integer' if integral else 'a number'} ({KEYS[f.name]})",
                )
            if not integral:
                object.__setattr__(self, f.name, float(value))
        try:
            _core.check_implementation(self.delay, self.counts_per_rev, self.noise_rms, self.jitter, self.seed)
        except ParameterError as exc:  # the core's rule, named as the user's field
            raise ParameterError(f"implementation.{exc.name}", getattr(self, exc.name), exc.rule) from None

    @property
    def ideal(self) -> bool:
        """True when no effect is on (the loop is the ideal sampled-data loop)."""
        return self.delay == 0 and self.counts_per_rev == 0 and self.noise_rms == 0.0 and self.jitter == 0.0

    @property
    def quantum(self) -> float:
        """The encoder's step 2π/N [rad] (0 without quantization)."""
        return 2.0 * math.pi / self.counts_per_rev if self.counts_per_rev else 0.0

    def core_args(self):
        """The tuple the C++ loop takes (None when ideal: the loop is then bit-identical to before)."""
        if self.ideal:
            return None
        return (self.delay, self.counts_per_rev, self.noise_rms, self.jitter, self.seed)

    def to_dict(self) -> dict:
        return asdict(self)

    def toml_lines(self) -> list[str]:
        """The ``[implementation]`` table (every key) that :meth:`from_table` reads back."""
        return ["[implementation]"] + [f"{k} = {v!r}" for k, v in self.to_dict().items()]

    @classmethod
    def from_table(cls, table, where: str = "[implementation]", error=ParameterError) -> Implementation:
        """An Implementation from a parsed ``[implementation]`` table (keys optional).

        Parameters
        ----------
        table : dict
            The table's keys (:data:`KEYS`).
        where : str
            How the table is named in messages (e.g. ``"[implementation]"``).
        error : type
            The exception to raise: called with one message naming ``<where> <key>``, the value
            and the rule (a ScenarioError, a SpecError; ParameterError gets (name, value, rule)).
        """

        def fail(key, value, rule):
            if error is ParameterError or issubclass(error, ParameterError):
                return error(f"{where} {key}", value, rule)
            return error(f"{where} {key}: {rule}, got {_short(value)}")

        if not isinstance(table, dict):
            raise fail("", table, f"expected a table with the keys {', '.join(KEYS)}")
        for key in table:
            if key not in KEYS:
                raise fail(_short(key), table[key], f"unknown key; expected one of {', '.join(KEYS)}")
        try:
            return cls(**table)
        except ParameterError as exc:
            key = exc.name.removeprefix("implementation.")
            raise fail(key, table.get(key, exc.value), exc.rule) from None


def implementation_arg(value, name: str = "implementation") -> Implementation:
    """None (ideal), an :class:`Implementation` or a dict of its fields, as an Implementation
    (errors name ``<name>.<field>``)."""
    if value is None:
        return Implementation()
    if isinstance(value, Implementation):
        return value
    if isinstance(value, dict):
        for key in value:
            if key not in KEYS:
                shown = key if isinstance(key, str) and len(key) <= 40 else _short(key)
                raise ParameterError(f"{name}.{shown}", value[key], f"unknown key; expected one of {', '.join(KEYS)}")
        try:
            return Implementation(**value)
        except ParameterError as exc:
            raise ParameterError(exc.name.replace("implementation", name, 1), exc.value, exc.rule) from None
    raise TypeError(f"{name}={_short(value)}: must be None, an nlhinf.Implementation or a dict of its fields")
