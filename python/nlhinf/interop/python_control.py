"""nlhinf's linear models as python-control ``StateSpace`` objects with named signals.

- :func:`plant`: the linearized plant in physical units, inputs u and the disturbances
  (W_n w0, W_d w1, W_f w2 as physical signals d0, d1, d2), output y − q_d;
- :func:`generalized_plant`: the standard form the synthesis solves (13)–(14) on, inputs
  (w, ũ), outputs (z, ỹ) — what ``control.hinfsyn(P, nmeas, ncon)`` takes;
- :func:`regulator`: the regulator as implemented, linearized at ξ = 0 (y − q_d → u);
- :func:`closed_loop`: the linear closed loop w → z, with the regulator as implemented (exact
  integrator) or as synthesized (estimated integrator, the standard-form central controller).

Signal names: states ``e1 … v1 … F1 …`` (``sigma1 …`` for the integrator), ``xi_…`` for the
regulator's states; inputs ``u1 …``, ``w0_1 …`` (unit disturbances) or ``d0_1 …`` (physical);
outputs ``z_u1 …``, ``z_e1 …``, ``z_v1 …``, ``z_i1 …``, ``y1 …``.

python-control is imported when a function is called: without it a function raises ImportError
saying how to install it.
"""

from __future__ import annotations

import numpy as np

from ..design.closed_loop import implemented_closed_loop, linear_regulator
from ..design.hinf import Design, closed_loop_matrix
from ..design.linearization import LinearModel, linearize
from ..design.problem import Problem


def _control():
    try:
        import control
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "nlhinf.interop.python_control needs python-control: pip install control "
            "(and slycot for control.norm(sys, 'inf') and hinfsyn)"
        ) from exc
    return control


def _model(obj) -> LinearModel:
    if isinstance(obj, LinearModel):
        return obj
    if isinstance(obj, Design):
        return obj.model
    if isinstance(obj, Problem):
        return linearize(obj)
    raise TypeError(f"{obj!r}: must be a Problem, LinearModel or Design")


def plant(model, literal: bool = False):
    """The linearized plant ẋ = A x + B_u u + B_d d, y − q_d = e + d0 in physical units.

    Parameters
    ----------
    model : Problem, LinearModel or Design
    literal : bool
        The leak-free linearization (formulation §3) instead of the synthesis model (§5).

    Returns
    -------
    control.StateSpace
        states (e, v, s); inputs ``u1 …`` then the physical disturbances ``d0_1 …`` (sensor,
        rad), ``d1_1 …`` (torque, N m), ``d2_1 …`` (friction state); outputs ``y1 …`` (y − q_d).
    """
    ct = _control()
    m = _model(model)
    n, n3 = m.dof, 3 * m.dof
    wt = m.weights
    A = np.array(m.A1_literal if literal else m.A1)[:n3, :n3]
    Bd = np.array(m.B1_literal if literal else m.B1)[:n3, :n3]
    scale = np.concatenate([wt.noise, wt.torque, wt.friction])
    with np.errstate(divide="ignore", invalid="ignore"):
        Bd = np.where(scale[None, :] > 0, Bd / np.where(scale > 0, scale, 1.0)[None, :], 0.0)
    if np.any(scale == 0):  # a zero weight hides the physical column: rebuild it from a unit-weight model
        unit = linearize(Problem(m.problem.plant, m.problem.q_d, eps=m.problem.eps, v_bar=m.problem.v_bar))
        Bd = np.array(unit.B1_literal if literal else unit.B1)[:n3, :n3]
    Bu = np.array(m.B2_physical)[:n3]
    C = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    D = np.hstack([np.zeros((n, n)), np.eye(n), np.zeros((n, 2 * n))])
    j = range(1, n + 1)
    inputs = [f"u{i}" for i in j] + [f"d{k}_{i}" for k in (0, 1, 2) for i in j]
    return ct.ss(
        A,
        np.hstack([Bu, Bd]),
        C,
        D,
        states=list(m.state_labels[:n3]),
        inputs=inputs,
        outputs=[f"y{i}" for i in j],
        name="nlhinf_plant",
    )


def generalized_plant(model):
    """The standard-form generalized plant of the synthesis: [z; ỹ] = P [w; ũ].

    ``ẋ = A1 x + B1 w + B2 ũ``, ``z = C1 x + D12 ũ``, ``ỹ = C2 x + D21 w`` (the matrices of
    :class:`~nlhinf.LinearModel`, with the leak). ``control.hinfsyn(P, nmeas=len(ỹ), ncon=n)``
    solves the same problem at ε = 0.

    Returns
    -------
    control.StateSpace
        states ``model.state_labels``; inputs ``model.disturbance_labels`` then ``ut1 …`` (ũ);
        outputs ``model.output_labels`` then the measurement labels.
    """
    ct = _control()
    m = _model(model)
    nz, ny = m.C1.shape[0], m.C2.shape[0]
    nw, nu = m.B1.shape[1], m.B2.shape[1]
    B = np.hstack([m.B1, m.B2])
    C = np.vstack([m.C1, m.C2])
    D = np.zeros((nz + ny, nw + nu))
    D[:nz, nw:] = m.D12
    D[nz:, :nw] = m.D21
    inputs = list(m.disturbance_labels) + [f"ut{i}" for i in range(1, nu + 1)]
    outputs = list(m.output_labels) + [f"yt_{s}" for s in m.measurement_labels]
    return ct.ss(
        m.A1, B, C, D, states=list(m.state_labels), inputs=inputs, outputs=outputs, name="nlhinf_generalized_plant"
    )


def regulator(design: Design, literal: bool = False):
    """The regulator as implemented, linearized at ξ = 0: input y − q_d, output u (physical).

    Returns
    -------
    control.StateSpace
        states ``xi_e1 …`` (and ``xi_sigma1 …``); inputs ``y1 …``; outputs ``u1 …``.
    """
    ct = _control()
    if not isinstance(design, Design):
        raise TypeError(f"design={design!r}: must be a Design")
    r = linear_regulator(design, literal)
    n = design.model.dof
    return ct.ss(
        r.A,
        r.B,
        r.C,
        np.zeros((n, n)),
        states=list(r.state_labels),
        inputs=[f"y{i}" for i in range(1, n + 1)],
        outputs=[f"u{i}" for i in range(1, n + 1)],
        name="nlhinf_regulator",
    )


def closed_loop(design: Design, implemented: bool = True, literal: bool = False):
    """The linear closed loop from the unit disturbances w to z.

    Parameters
    ----------
    design : Design
    implemented : bool
        The regulator as implemented (default: exact integrator; inputs w0, w1, w2) or as
        synthesized (the central controller of the standard form, with its estimate of σ;
        inputs w0, w1, w2 and, with integral action, w3).
    literal : bool
        Leak-free plant and observer drift (it keeps the n eigenvalues at 0 of the conserved
        friction quantity: not stable).

    Returns
    -------
    control.StateSpace
        states: the plant's then ``xi_…``; inputs ``w0_1 …``; outputs ``z_…``.
    """
    ct = _control()
    if not isinstance(design, Design):
        raise TypeError(f"design={design!r}: must be a Design")
    m = design.model
    if implemented:
        loop = implemented_closed_loop(design, literal)
        return ct.ss(
            loop.A,
            loop.B,
            loop.C,
            np.zeros((loop.C.shape[0], loop.B.shape[1])),
            states=list(loop.state_labels),
            inputs=list(loop.input_labels),
            outputs=list(loop.output_labels),
            name="nlhinf_closed_loop",
        )
    A = np.array(m.A1_literal if literal else m.A1)
    B1 = np.array(m.B1_literal if literal else m.B1)
    Acl = closed_loop_matrix(A, B1, m.B2, m.C2, design.P, design.Z, design.gamma)
    Bcl = np.vstack([B1, design.Z @ m.C2.T @ m.D21])
    Ccl = np.hstack([m.C1, -m.D12 @ m.B2.T @ design.P])
    states = list(m.state_labels) + ["xi_" + s for s in m.state_labels]
    return ct.ss(
        Acl,
        Bcl,
        Ccl,
        np.zeros((Ccl.shape[0], Bcl.shape[1])),
        states=states,
        inputs=list(m.disturbance_labels),
        outputs=list(m.output_labels),
        name="nlhinf_closed_loop_synthesis",
    )
