"""Who ``nlhinf compare`` compares, and how its report names them: the paper's design, then every
controller kind with a tuning search space (nlhinf.control.registry); and the range its
sampled-data margins are searched over. Shared by the comparison (:mod:`nlhinf.study.compare`)
and its report (:mod:`nlhinf.study.compare_report`)."""

from __future__ import annotations

from ..control.registry import KINDS, tunable

#: The contender that is not tuned: the paper's design at γ = 350.
PAPER = ("paper", "H∞, the paper's design (γ = 350)")
#: Ours: the contender issue #10's targets are stated for.
OURS = "hinf_weighted"
#: The sampled-data search's upper end [s] and largest extra delay [samples] (beyond: reported as ≥).
SAMPLED_T_MAX, SAMPLED_MAX_DELAY = 0.1, 50


def contender_list() -> tuple:
    """The contenders in report order, (key, label): the paper's design, then every controller kind
    with a tuning search space (nlhinf.control.registry), the H∞ designs first, each in registry order."""
    tuned = [KINDS[name] for name in tunable()]
    ordered = [k for k in tuned if k.hinf] + [k for k in tuned if not k.hinf]
    return (PAPER,) + tuple((k.name, _space(k).contender or f"{_space(k).label} tuned") for k in ordered)


def hinf_keys() -> tuple:
    """The contenders that are H∞ designs (the report compares them with the others)."""
    return ("paper",) + tuple(name for name in tunable() if KINDS[name].hinf)


def short_name(key: str) -> str:
    """A contender's name on a figure axis."""
    if key == "paper":
        return "H∞ paper\n(γ = 350)"
    kind = KINDS.get(key)
    return (kind.search.short or key) if kind is not None and kind.search is not None else key


def _space(kind):
    assert kind.search is not None  # tunable() kinds
    return kind.search
