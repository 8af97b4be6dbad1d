"""Every [controller] key of every kind says what it is (a unit or a rule): what its help shows."""

from __future__ import annotations

from nlhinf.control.registry import KINDS, get_kind


def test_every_controller_key_is_documented():
    for kind in KINDS.values():
        for key in kind.keys:
            assert key.doc.strip(), f"{kind.name}.{key.name}"


def test_the_torque_limit_key_says_its_unit_and_its_default():
    for name in ("pd_gravity", "pid", "friction_observer", "adrc"):
        limit = next(k for k in get_kind(name).keys if k.name == "torque_limit")
        assert limit.doc.startswith("[N m]") and "default" in limit.doc, name
