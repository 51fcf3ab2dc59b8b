"""The paper's Figs. 2 and 3 (positions and forces of master and slave over time) and a comparison."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt

from hadamard_contact_ros.bilateral.simulate import BilateralRun

TITLES = {
    'modal': 'Fig. 3: modal control (position in difference mode, force in sum mode)',
    'position_symmetric': 'Fig. 2: position symmetric (difference-mode position control only)',
    'position_symmetric_dob': 'Position symmetric with sum-mode DOB',
}


def plot_run(run: BilateralRun, path: Path, title: str, wall: float | None = None) -> Path:
    """Positions (top) and forces (bottom) of master and slave; forces as applied by hand and wall."""
    n = len(run.f_h)
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax1.plot(run.t, run.x_m * 1e3, label='master $x_m$')
    ax1.plot(run.t, run.x_s * 1e3, '--', label='slave $x_s$')
    if wall is not None:
        ax1.axhline(wall * 1e3, color='0.6', lw=0.8, ls=':', label='wall')
    ax1.set_ylabel('position [mm]')
    ax1.legend(loc='upper right')
    ax1.grid(alpha=0.3)
    ax2.plot(run.t[:n], run.f_h, label='operator on master $f_h$')
    ax2.plot(run.t[:n], -run.f_e, '--', label='wall on slave, $-f_e$')
    ax2.plot(run.t[:n], run.f_h + run.f_e, color='0.4', lw=0.8, label='$f_h + f_e$ (action-reaction error)')
    ax2.set_ylabel('force [N]')
    ax2.set_xlabel('time [s]')
    ax2.legend(loc='upper right')
    ax2.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_comparison(runs: Mapping[str, BilateralRun], path: Path) -> Path:
    """Operator force, position error and action-reaction error of several runs on one time axis."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    for name, run in runs.items():
        n = len(run.f_h)
        axes[0].plot(run.t[:n], run.f_h, label=name)
        axes[1].plot(run.t, (run.x_m - run.x_s) * 1e6, label=name)
        axes[2].plot(run.t[:n], run.f_h + run.f_e, label=name)
    # The impact spike at first contact would flatten the rest: scale to the bulk, say what is cut.
    import numpy as np
    ar = np.concatenate([np.abs(r.f_h + r.f_e) for r in runs.values()])
    lim = 1.5 * float(np.percentile(ar, 99.0)) if ar.size else 1.0
    if ar.size and ar.max() > lim > 0:
        axes[2].set_ylim(-lim, lim)
        axes[2].set_title(f'impact peaks up to {ar.max():.1f} N cut off', fontsize=8)
    axes[0].set_ylabel('operator force $f_h$ [N]')
    axes[1].set_ylabel('$x_m - x_s$ [µm]')
    axes[2].set_ylabel('$f_h + f_e$ [N]')
    axes[2].set_xlabel('time [s]')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(loc='upper right', fontsize=8)
    fig.suptitle('Controllers compared on the same experiment', fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
