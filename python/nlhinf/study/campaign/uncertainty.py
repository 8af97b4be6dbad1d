"""Uncertain parameters: how one coefficient, initial condition or disturbance knob varies.

A declaration (:class:`Uncertain`) says how a scalar varies around its nominal value: a box
(± percent of the nominal, or absolute ``[lo, hi]``) and a distribution on it (uniform, or a
normal truncated to the box). Resolved against the nominal it becomes a :class:`Knob`: a name,
its box and an inverse CDF that maps a uniform number u in [0, 1) to a value. A run draws one u
per knob from its own generator (see :func:`run_seed`), so every sampled value is a pure
function of (campaign seed, run index, knob position).

Names follow :meth:`nlhinf.Plant.coefficients` (``arm.m11``, ``friction.fc[1]``) and, for the
initial state, ``initial.q[0]``, ``initial.v[1]``, ``initial.s[0]``. Patterns select several at
once: ``"*"`` (every plant coefficient), ``"arm.*"``, ``"friction.*"``, and a vector name without
its index (``"friction.fc"``, ``"initial.q"``) for every joint; a more specific name wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from scipy import special

from ..._validate import file_number
from ...errors import CampaignError as CampaignError  # re-exported: its home before errors.py
from ...errors import short_repr as _short

_DISTRIBUTIONS = ("uniform", "normal")
SPEC_KEYS = ("pct", "range", "dist", "sigma_pct", "sigma")


def shown_key(key) -> str:
    """A table or key as written when it is a short plain name, else quoted and shortened."""
    if isinstance(key, str) and 0 < len(key) <= 60 and key.isprintable() and not any(c in key for c in " \"'"):
        return key
    return _short(key)


def finite_number(value, where: str) -> float:
    """A finite number of a campaign file, or a CampaignError naming ``where``."""
    return file_number(value, where, CampaignError)


@dataclass(frozen=True)
class Uncertain:
    """How one scalar varies: a box around its nominal value and a distribution on it.

    Give the box as ``pct`` (± percent of |nominal|) or as ``lo``/``hi`` (absolute). ``dist`` is
    ``"uniform"`` on the box or ``"normal"``: mean = the nominal, standard deviation ``sigma``
    (absolute) or ``sigma_pct`` (percent of |nominal|), truncated to the box (to ±3σ when no box
    is given). Use the constructors :meth:`percent`, :meth:`between` and :meth:`normal`.

    Examples
    --------
    >>> from nlhinf import Uncertain
    >>> Uncertain.percent(5)                          # uniform on nominal·[0.95, 1.05]
    Uncertain(pct=5, lo=None, hi=None, dist='uniform', sigma_pct=None, sigma=None)
    >>> Uncertain.between(0.8, 1.2)                   # uniform on [0.8, 1.2]
    Uncertain(pct=None, lo=0.8, hi=1.2, dist='uniform', sigma_pct=None, sigma=None)
    >>> Uncertain.normal(sigma_pct=2, pct=5)          # N(nominal, (2 %)²) truncated to ±5 %
    Uncertain(pct=5, lo=None, hi=None, dist='normal', sigma_pct=2, sigma=None)
    """

    pct: float | None = None
    lo: float | None = None
    hi: float | None = None
    dist: str = "uniform"
    sigma_pct: float | None = None
    sigma: float | None = None

    @classmethod
    def percent(cls, pct: float) -> Uncertain:
        """Uniform on nominal ± pct % (pct ≥ 0)."""
        return cls(pct=pct)

    @classmethod
    def between(cls, lo: float, hi: float) -> Uncertain:
        """Uniform on [lo, hi] (absolute values)."""
        return cls(lo=lo, hi=hi)

    @classmethod
    def normal(cls, *, sigma_pct=None, sigma=None, pct=None, lo=None, hi=None) -> Uncertain:
        """Normal around the nominal, truncated to the box (±pct %, [lo, hi], or ±3σ)."""
        return cls(pct=pct, lo=lo, hi=hi, dist="normal", sigma_pct=sigma_pct, sigma=sigma)

    def check(self, where: str) -> None:
        """The rules that do not need the nominal (the messages name ``where``)."""
        if self.dist not in _DISTRIBUTIONS:
            raise CampaignError(
                f"{where}: dist must be one of {', '.join(map(repr, _DISTRIBUTIONS))}, got {_short(self.dist)}"
            )
        if self.pct is not None and (self.lo is not None or self.hi is not None):
            raise CampaignError(f"{where}: give the box once, as pct or as range = [lo, hi]")
        if (self.lo is None) != (self.hi is None):
            raise CampaignError(f"{where}: range needs both ends [lo, hi]")
        if self.pct is not None and finite_number(self.pct, f"{where} pct") < 0:
            raise CampaignError(f"{where}: pct must be >= 0, got {self.pct!r}")
        if self.lo is not None:
            lo, hi = finite_number(self.lo, f"{where} range[0]"), finite_number(self.hi, f"{where} range[1]")
            if lo > hi:
                raise CampaignError(f"{where}: range must have lo <= hi, got [{lo!r}, {hi!r}]")
        if self.dist == "uniform":
            if self.sigma is not None or self.sigma_pct is not None:
                raise CampaignError(f'{where}: sigma and sigma_pct are for dist = "normal"')
            if self.pct is None and self.lo is None:
                raise CampaignError(f"{where}: give the box as pct or as range = [lo, hi]")
        else:
            if (self.sigma is None) == (self.sigma_pct is None):
                raise CampaignError(f'{where}: dist = "normal" needs one of sigma or sigma_pct')
            key = "sigma" if self.sigma is not None else "sigma_pct"
            if finite_number(getattr(self, key), f"{where} {key}") <= 0:
                raise CampaignError(f"{where}: {key} must be > 0, got {getattr(self, key)!r}")

    def resolve(self, name: str, nominal: float, where: str) -> Knob:
        """The knob of this declaration for a scalar with this nominal value."""
        self.check(where)
        nominal = float(nominal)
        scale = abs(nominal)
        if self.dist == "normal":
            sigma = float(self.sigma) if self.sigma is not None else float(cast(float, self.sigma_pct)) / 100.0 * scale
            if not sigma > 0:
                raise CampaignError(f"{where}: sigma_pct of a zero nominal is zero; give sigma (absolute)")
        else:
            sigma = 0.0
        if self.pct is not None:
            lo, hi = nominal - self.pct / 100.0 * scale, nominal + self.pct / 100.0 * scale
        elif self.lo is not None:
            lo, hi = float(self.lo), float(cast(float, self.hi))
        else:  # normal without a box: ±3σ
            lo, hi = nominal - 3.0 * sigma, nominal + 3.0 * sigma
        if self.dist == "normal" and not lo < hi:
            raise CampaignError(f"{where}: a normal distribution needs a box with lo < hi, got [{lo!r}, {hi!r}]")
        return Knob(name=name, nominal=nominal, lo=lo, hi=hi, dist=self.dist, mean=nominal, sigma=sigma)

    def to_dict(self) -> dict:
        """The declaration as the TOML inline table that :func:`uncertain_from_toml` reads."""
        out: dict = {}
        if self.dist != "uniform":
            out["dist"] = self.dist
        if self.pct is not None:
            out["pct"] = float(self.pct)
        if self.lo is not None:
            out["range"] = [float(self.lo), float(cast(float, self.hi))]
        if self.sigma is not None:
            out["sigma"] = float(self.sigma)
        if self.sigma_pct is not None:
            out["sigma_pct"] = float(self.sigma_pct)
        return out


def uncertain_from_toml(value, where: str) -> Uncertain:
    """An :class:`Uncertain` from a TOML value: ``"±5%"`` (also ``"+-5%"``) or an inline table
    with ``pct``, ``range = [lo, hi]``, ``dist``, ``sigma_pct``, ``sigma``."""
    if isinstance(value, str):
        text = value.strip().replace(" ", "")
        for prefix in ("±", "+-", "+/-"):
            if text.startswith(prefix) and text.endswith("%"):
                try:
                    pct = float(text[len(prefix) : -1])
                except ValueError:
                    break
                u = Uncertain(pct=pct)
                u.check(where)
                return u
        raise CampaignError(
            f'{where}: expected "±P%" or a table such as {{ pct = 5 }} or {{ range = [lo, hi] }}, got {_short(value)}'
        )
    if not isinstance(value, dict):
        raise CampaignError(
            f'{where}: expected "±P%" or a table such as {{ pct = 5 }}, got {type(value).__name__} {_short(value)}'
        )
    for key in value:
        if key not in SPEC_KEYS:
            raise CampaignError(f"{where} {shown_key(key)}: unknown key; expected one of {', '.join(SPEC_KEYS)}")
    kwargs: dict = {}
    if "range" in value:
        rng = value["range"]
        if not isinstance(rng, list) or len(rng) != 2:
            raise CampaignError(f"{where} range: expected [lo, hi], got {_short(rng)}")
        kwargs["lo"] = finite_number(rng[0], f"{where} range[0]")
        kwargs["hi"] = finite_number(rng[1], f"{where} range[1]")
    for key in ("pct", "sigma_pct", "sigma"):
        if key in value:
            kwargs[key] = finite_number(value[key], f"{where} {key}")
    if "dist" in value:
        kwargs["dist"] = value["dist"]
    u = Uncertain(**kwargs)
    u.check(where)
    return u


@dataclass(frozen=True)
class Knob:
    """One sampled scalar of a run: its name, nominal value, box [lo, hi] and distribution.

    ``dist`` is "uniform", "normal" (mean, sigma, truncated to the box), "loguniform" (uniform
    in log on [lo, hi] with 0 < lo) or "angle" (uniform on [lo, hi), a phase).
    """

    name: str
    nominal: float
    lo: float
    hi: float
    dist: str = "uniform"
    mean: float = 0.0
    sigma: float = 0.0

    @property
    def fixed(self) -> bool:
        """True when the box is one point (the knob is a constant)."""
        return self.lo == self.hi

    def value(self, u: float) -> float:
        """The value at the uniform number u in [0, 1) (the inverse CDF of the distribution),
        computed with scalar arithmetic so it does not depend on how runs are grouped."""
        lo, hi = self.lo, self.hi
        if lo == hi:
            return lo
        if self.dist in ("uniform", "angle"):
            x = lo + u * (hi - lo)
        elif self.dist == "loguniform":
            x = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
        else:
            x = _truncated_normal_ppf(u, (lo - self.mean) / self.sigma, (hi - self.mean) / self.sigma)
            x = self.mean + self.sigma * x
        return min(max(x, lo), hi)

    def describe(self) -> dict:
        out = {"nominal": self.nominal, "lo": self.lo, "hi": self.hi, "dist": self.dist}
        if self.dist == "normal":
            out.update(mean=self.mean, sigma=self.sigma)
        return out


def _truncated_normal_ppf(u: float, a: float, b: float) -> float:
    """Quantile u of the standard normal truncated to [a, b] (a < b).

    In the upper tail (a > 0) the mirrored formula keeps the CDF differences accurate.
    """
    if a > 0.0:
        return -_truncated_normal_ppf(1.0 - u, -b, -a)
    pa, pb = float(special.ndtr(a)), float(special.ndtr(b))
    p = pa + u * (pb - pa)
    p = min(max(p, pa), pb)
    return float(special.ndtri(p))


def run_seed(campaign_seed: int, run: int) -> int:
    """The seed of one run: a 63-bit integer from ``numpy.random.SeedSequence(campaign_seed,
    spawn_key=(run,))``, so each run has its own independent stream whatever the chunking.

    The run's values are then ``numpy.random.default_rng(run_seed(...)).random(knob_count)``
    mapped through each knob's inverse CDF, followed by its noise realizations.
    """
    state = np.random.SeedSequence(int(campaign_seed), spawn_key=(int(run),)).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


def draw_uniforms(seed: int, count: int) -> tuple[np.random.Generator, np.ndarray]:
    """The run's generator and its ``count`` uniform numbers (the knobs' u), in knob order."""
    rng = np.random.default_rng(int(seed))
    return rng, rng.random(count)
