"""Disturbance classes of a campaign: constant, step, sinusoid over a band, band-limited noise.

Each class acts on one channel of w = (w0, w1, w2) (w0: measurement noise on y = q + w0 [rad],
w1: joint torque [N m], w2: the friction-state disturbance) and on some joints (default: all),
with its own knobs per joint, sampled like the plant's coefficients (see
:mod:`nlhinf.study.campaign.uncertainty`):

==========  ===========================================================================
constant    w(t) = A, A uniform in ``amplitude`` = [lo, hi]
step        w(t) = A for t ≥ t0, 0 before; A in ``amplitude``, t0 uniform in ``at``
sinusoid    w(t) = A sin(2π f t + φ); A in ``amplitude`` (≥ 0), f log-uniform in ``frequency``
            [Hz], φ uniform in [0, 2π)
noise       white Gaussian noise band-passed to ``band`` [Hz] (an FFT mask over the run) and
            scaled to RMS A, A in ``amplitude`` (≥ 0); its realization comes from the run's
            seed, drawn after the knobs
==========  ===========================================================================

The disturbance of a run is the sum of its classes, sampled at t_k = k·dt and held over each
step (as :func:`nlhinf.simulate` takes it). The tables of a chunk's runs are built together, one
array operation per class and joint over all the runs (:func:`disturbance_tables`); each run's
row is the same contiguous row operation, in the same order, as for that run alone, so a run's
table does not depend on the chunk it is built in.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from ...errors import short_repr as _short
from .uncertainty import CampaignError, Knob, finite_number, shown_key

CHANNELS = ("w0", "w1", "w2")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _range(value, where: str, minimum: float | None = None) -> tuple[float, float]:
    if isinstance(value, (list, tuple)):
        if len(value) != 2:
            raise CampaignError(f"{where}: expected a number or [lo, hi], got {_short(value)}")
        lo, hi = finite_number(value[0], f"{where}[0]"), finite_number(value[1], f"{where}[1]")
    else:
        lo = hi = finite_number(value, where)
    if lo > hi:
        raise CampaignError(f"{where}: must have lo <= hi, got [{lo!r}, {hi!r}]")
    if minimum is not None and lo < minimum:
        raise CampaignError(f"{where}: must be >= {minimum:g}, got {lo!r}")
    return lo, hi


@dataclass(frozen=True)
class Disturbance:
    """Base of the disturbance classes: a channel, joints (None: all) and an amplitude range."""

    kind = "disturbance"
    channel: str = "w1"
    amplitude: tuple = (0.0, 0.0)
    joints: tuple | None = None
    name: str | None = None

    def label(self, index: int) -> str:
        """The column prefix of this entry's knobs: ``disturbances.<name>``."""
        return self.name if self.name is not None else f"{self.kind}{index}"

    def check(self, where: str, dof: int, horizon: float, dt: float) -> None:
        if self.channel not in CHANNELS:
            raise CampaignError(
                f"{where} channel: expected one of {', '.join(map(repr, CHANNELS))}, got {_short(self.channel)}"
            )
        if self.name is not None and (not isinstance(self.name, str) or not _NAME.match(self.name)):
            raise CampaignError(f"{where} name: must be an identifier (letters, digits, _), got {_short(self.name)}")
        if self.joints is not None:
            if not isinstance(self.joints, (list, tuple)) or not self.joints:
                raise CampaignError(
                    f"{where} joints: expected a non-empty list of joint indices, got {_short(self.joints)}"
                )
            for j in self.joints:
                if isinstance(j, bool) or not isinstance(j, (int, np.integer)) or not 0 <= j < dof:
                    raise CampaignError(
                        f"{where} joints: every entry must be a joint index in [0, {dof - 1}], got {_short(j)}"
                    )
            if len(set(self.joints)) != len(self.joints):
                raise CampaignError(f"{where} joints: a joint is listed twice: {_short(list(self.joints))}")
        _range(self.amplitude, f"{where} amplitude", 0.0 if self.kind in ("sinusoid", "noise") else None)

    def selected(self, dof: int) -> tuple:
        return tuple(range(dof)) if self.joints is None else tuple(int(j) for j in self.joints)

    def knobs(self, index: int, dof: int) -> list[Knob]:
        """The sampled scalars of this entry, per joint (in a fixed order)."""
        lo, hi = _range(self.amplitude, "amplitude")
        base = f"disturbances.{self.label(index)}"
        return [Knob(f"{base}.amplitude[{j}]", 0.5 * (lo + hi), lo, hi) for j in self.selected(dof)]

    def add_to(self, w: np.ndarray, t, dof: int, value, rngs) -> None:
        """Add this entry's signal to the tables ``w`` of m runs, in place.

        ``w`` is (m, 3n) for constants (``t`` None) or (m, steps, 3n) on the grid ``t``;
        ``value(knob)`` is the (m,) column of the runs' values of this entry's knob (``amplitude``,
        ``at``, ...: the name after ``disturbances.<label>.``, with ``[j]``); ``rngs`` are the
        runs' generators (the noise draws its realizations from them, in entry and joint order).
        """
        raise NotImplementedError

    def constant(self) -> bool:
        """True when the signal is the same at every step (no table needed)."""
        return False

    def to_dict(self) -> dict:
        out = {"kind": self.kind, "channel": self.channel, "amplitude": list(_range(self.amplitude, "amplitude"))}
        if self.joints is not None:
            out["joints"] = [int(j) for j in self.joints]
        if self.name is not None:
            out["name"] = self.name
        return out


@dataclass(frozen=True)
class ConstantDisturbance(Disturbance):
    """w = A on the channel's joints for the whole run."""

    kind = "constant"

    def constant(self) -> bool:
        return True

    def add_to(self, w, t, dof, value, rngs):
        col0 = CHANNELS.index(self.channel) * dof
        for j in self.selected(dof):
            a = value(f"amplitude[{j}]")
            w[..., col0 + j] += a if w.ndim == 2 else a[:, None]


@dataclass(frozen=True)
class StepDisturbance(Disturbance):
    """w = A from t0 on (0 before); t0 uniform in ``at`` [s]."""

    kind = "step"
    at: tuple = (0.0, 0.0)

    def check(self, where, dof, horizon, dt):
        super().check(where, dof, horizon, dt)
        lo, hi = _range(self.at, f"{where} at", 0.0)
        if hi > horizon:
            raise CampaignError(f"{where} at: must lie within the horizon [0, {horizon:g}] s, got {_short(self.at)}")

    def knobs(self, index, dof):
        lo, hi = _range(self.at, "at")
        base = f"disturbances.{self.label(index)}"
        return super().knobs(index, dof) + [
            Knob(f"{base}.at[{j}]", 0.5 * (lo + hi), lo, hi) for j in self.selected(dof)
        ]

    def add_to(self, w, t, dof, value, rngs):
        col0 = CHANNELS.index(self.channel) * dof
        for j in self.selected(dof):
            first = np.searchsorted(t, value(f"at[{j}]"), side="left")  # the first t_k >= t0
            for i, (k, a) in enumerate(zip(first.tolist(), value(f"amplitude[{j}]").tolist())):
                w[i, k:, col0 + j] += a

    def to_dict(self):
        return {**super().to_dict(), "at": list(_range(self.at, "at"))}


@dataclass(frozen=True)
class SinusoidDisturbance(Disturbance):
    """w = A sin(2π f t + φ): f log-uniform in ``frequency`` [Hz], φ uniform in [0, 2π)."""

    kind = "sinusoid"
    frequency: tuple = (1.0, 1.0)

    def check(self, where, dof, horizon, dt):
        super().check(where, dof, horizon, dt)
        lo, hi = _range(self.frequency, f"{where} frequency")
        if lo <= 0:
            raise CampaignError(f"{where} frequency: must be > 0 Hz, got {_short(self.frequency)}")
        if hi > 0.5 / dt:
            raise CampaignError(
                f"{where} frequency: must be at most the Nyquist frequency 1/(2 dt) = "
                f"{0.5 / dt:g} Hz, got {_short(self.frequency)}"
            )

    def knobs(self, index, dof):
        lo, hi = _range(self.frequency, "frequency")
        base = f"disturbances.{self.label(index)}"
        out = super().knobs(index, dof)
        out += [
            Knob(f"{base}.frequency[{j}]", math.sqrt(lo * hi), lo, hi, dist="loguniform") for j in self.selected(dof)
        ]
        out += [Knob(f"{base}.phase[{j}]", 0.0, 0.0, 2.0 * math.pi, dist="angle") for j in self.selected(dof)]
        return out

    def add_to(self, w, t, dof, value, rngs):
        col0 = CHANNELS.index(self.channel) * dof
        row = np.empty(len(t))  # one run's signal at a time: it stays in cache
        for j in self.selected(dof):
            knobs = zip(*(value(f"{k}[{j}]").tolist() for k in ("amplitude", "frequency", "phase")))
            for i, (a, f, phi) in enumerate(knobs):
                np.multiply(2.0 * math.pi * f, t, out=row)
                row += phi
                np.sin(row, out=row)
                row *= a
                w[i, :, col0 + j] += row

    def to_dict(self):
        return {**super().to_dict(), "frequency": list(_range(self.frequency, "frequency"))}


@dataclass(frozen=True)
class NoiseDisturbance(Disturbance):
    """Band-limited Gaussian noise of RMS A: white noise with every FFT bin outside ``band`` [Hz]
    set to zero, then scaled to RMS A over the run."""

    kind = "noise"
    band: tuple = field(default=(0.0, 1.0))

    def check(self, where, dof, horizon, dt):
        super().check(where, dof, horizon, dt)
        lo, hi = _range(self.band, f"{where} band", 0.0)
        if not lo < hi:
            raise CampaignError(f"{where} band: must have lo < hi, got {_short(self.band)}")
        if hi > 0.5 / dt:
            raise CampaignError(
                f"{where} band: must end at most at the Nyquist frequency 1/(2 dt) = {0.5 / dt:g} Hz, "
                f"got {_short(self.band)}"
            )
        steps = int(round(horizon / dt))
        freqs = np.fft.rfftfreq(steps, dt)
        if not np.any((freqs >= lo) & (freqs <= hi) & (freqs > 0)):
            raise CampaignError(
                f"{where} band: holds no frequency of a {horizon:g} s run (resolution "
                f"{1.0 / horizon:g} Hz, above 0 Hz); widen it"
            )

    def add_to(self, w, t, dof, value, rngs):
        col0 = CHANNELS.index(self.channel) * dof
        steps = w.shape[1]
        dt = float(t[1] - t[0]) if steps > 1 else 1.0
        lo, hi = _range(self.band, "band")
        freqs = np.fft.rfftfreq(steps, dt)
        keep = (freqs >= lo) & (freqs <= hi) & (freqs > 0)
        drop = ~keep
        white = np.empty(steps)
        for j in self.selected(dof):
            for i, (rng, a) in enumerate(zip(rngs, value(f"amplitude[{j}]").tolist())):
                rng.standard_normal(out=white)  # each run's own stream, in entry and joint order
                spectrum = np.fft.rfft(white)
                spectrum[drop] = 0.0
                signal = np.fft.irfft(spectrum, n=steps)
                rms = math.sqrt(float(np.mean(signal * signal)))
                if rms > 0.0 and a != 0.0:
                    signal *= a / rms
                    w[i, :, col0 + j] += signal

    def to_dict(self):
        return {**super().to_dict(), "band": list(_range(self.band, "band"))}


KINDS = {cls.kind: cls for cls in (ConstantDisturbance, StepDisturbance, SinusoidDisturbance, NoiseDisturbance)}
_EXTRA_KEYS = {"constant": (), "step": ("at",), "sinusoid": ("frequency",), "noise": ("band",)}
_COMMON_KEYS = ("kind", "channel", "joints", "amplitude", "name")


def disturbance_from_toml(table, where: str) -> Disturbance:
    """One ``[[disturbances]]`` entry (see the module docstring for its keys)."""
    if not isinstance(table, dict):
        raise CampaignError(f"{where}: expected a table, got {type(table).__name__}")
    kind = table.get("kind")
    if kind not in KINDS:
        raise CampaignError(f"{where} kind: expected one of {', '.join(map(repr, KINDS))}, got {_short(kind)}")
    allowed = _COMMON_KEYS + _EXTRA_KEYS[kind]
    for key in table:
        if key not in allowed:
            raise CampaignError(
                f"{where} {shown_key(key)}: unknown key for kind = {kind!r}; expected one of {', '.join(allowed)}"
            )
    for key in ("amplitude",) + _EXTRA_KEYS[kind]:
        if key not in table:
            raise CampaignError(f"{where} {key}: required for kind = {kind!r}")
    kwargs = {k: v for k, v in table.items() if k != "kind"}
    for key in ("amplitude",) + _EXTRA_KEYS[kind]:
        kwargs[key] = _range(table[key], f"{where} {key}")
    if "joints" in kwargs and isinstance(kwargs["joints"], list):
        kwargs["joints"] = tuple(kwargs["joints"])
    return KINDS[kind](**kwargs)


def disturbance_tables(entries, labels, dof: int, steps: int, dt: float, columns, rngs):
    """The w of m runs: None (no entry), an (m, 3n) array (constants only) or (m, steps, 3n).

    ``columns(name)`` is the (m,) column of the runs' values of the knob ``name``; ``rngs`` the
    runs' generators after their knob draws.
    """
    if not entries:
        return None
    m, nw = len(rngs), 3 * dof
    tables = not all(e.constant() for e in entries)
    t = np.arange(steps) * dt if tables else None
    w = np.zeros((m, steps, nw) if tables else (m, nw))
    for e, label in zip(entries, labels):
        prefix = f"disturbances.{label}."
        e.add_to(w, t, dof, lambda name, prefix=prefix: columns(prefix + name), rngs)
    return w
