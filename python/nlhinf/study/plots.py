"""Matplotlib views of simulation results (imported lazily: matplotlib is slow to load)."""

from __future__ import annotations


def plot_result(result, axes=None, label=None):
    """Three stacked axes: q against q_d, Fd with F̂, and τ. Returns the axes."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(6, 7), sharex=True)
    ax_q, ax_f, ax_tau = axes
    t = result.t
    for i in range(result.q.shape[1]):
        ax_q.plot(t, result.q[:, i], label=f"q{i + 1}" + (f" {label}" if label else ""))
        ax_q.axhline(result.q_d[i], ls="--", lw=0.8, color=f"C{i}")
        ax_f.plot(t, result.Fd[:, i], color=f"C{i}", label=f"Fd{i + 1}")
        ax_f.plot(t, result.F_hat[:, i], color=f"C{i}", ls=":", label=f"F̂{i + 1}")
        ax_tau.plot(t, result.tau[:, i], color=f"C{i}", label=f"τ{i + 1}")
    ax_q.set_ylabel("q [rad]")
    ax_f.set_ylabel("friction [N m]")
    ax_tau.set_ylabel("τ [N m]")
    ax_tau.set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    return axes
