"""Matplotlib views of simulation results (imported lazily: matplotlib is slow to load)."""

from __future__ import annotations


def plot_result(result, axes=None, label=None):
    """Three stacked axes: q against q_d, the friction state with the controller's estimate (if
    it has one), and τ. Returns the axes."""
    import matplotlib.pyplot as plt

    if result.batch:
        raise TypeError("plot() is for a single run; use result[i].plot()")
    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(6, 7), sharex=True)
    ax_q, ax_f, ax_tau = axes
    t = result.t
    names = result.labels()
    try:
        estimate = result.F_hat
    except AttributeError:
        estimate = None
    unit = "N m" if result.friction_state == "F" else "rad"
    for i in range(result.dof):
        ax_q.plot(t, result.q[:, i], label=names["q"][i] + (f" {label}" if label else ""))
        ax_q.axhline(result.q_d[i], ls="--", lw=0.8, color=f"C{i}")
        ax_f.plot(t, result.s[:, i], color=f"C{i}", label=names["s"][i])
        if estimate is not None:
            ax_f.plot(t, estimate[:, i], color=f"C{i}", ls=":", label=names["s"][i] + " estimate")
        ax_tau.plot(t, result.tau[:, i], color=f"C{i}", label=names["tau"][i])
    ax_q.set_ylabel("q [rad]")
    ax_f.set_ylabel(f"friction state [{unit}]")
    ax_tau.set_ylabel("τ [N m]")
    ax_tau.set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return axes
