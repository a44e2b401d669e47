"""Result plots (PNG): SPT force–displacement with the experimental curve (study Fig. 7); MPT
stress–strain (Figs. 9/11); relative bond count and relative overlap against strain with the
threshold point marked (Figs. 10/12).  Several results can be overlaid."""
from __future__ import annotations

import numpy as np

from ..io.atomic import pyplot, save_png



def plot_experiment(ax, experiment="auto", preset=None):
    """Draw the study's averaged experimental SPT curve (theory.md, section 10) on ``ax``:
    ``experiment`` "coated", "uncoated", None (none) or "auto" (uncoated for the uncoated
    ``preset``, else coated)."""
    if experiment == "auto":
        experiment = "uncoated" if preset == "uncoated" else "coated"
    if experiment:
        from ..data.curves import curve
        c = curve(experiment)
        ax.plot(c.displacement_m * 1e3, c.force_N, "k--", label=f"experiment ({experiment} avg.)")


def spt_plot(results, path, labels=None, experiment="auto"):
    """Force–displacement of SPT results with the study's averaged experimental curve:
    ``experiment`` "coated", "uncoated", None (no curve) or "auto" (uncoated for the uncoated
    preset, else coated)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, r in enumerate(results):
        u = r.series["displacement_m"] * 1e3
        ax.plot(u, r.series["punch_force_N"], label=(labels[k] if labels else f"{r.config.get('preset', '')} sim"))
        cp = r.summary.get("crushing_displacement_m")
        if cp is not None and np.isfinite(cp):
            ax.plot([cp * 1e3], [r.summary["crushing_force_N"]], "o", color="C%d" % k)
    plot_experiment(ax, experiment, results[0].config.get("preset") if results else None)
    ax.set_xlabel("punch displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path)


def threshold_text(r) -> str:
    """The strain threshold of an MPT result as a person reads it (stress rule or force rule)."""
    c = r.config
    F = c.get("threshold_N", 1e3)
    if c.get("threshold_rule") == "stress" and c.get("threshold_stress_Pa"):
        return f"{c['threshold_stress_Pa'] / 1e6:.3g} MPa"
    return f"{F:g} N"


def mpt_plots(results, stress_path, bonds_path, labels=None):
    """Two PNGs.  ``stress_path``: left, stress against strain from the threshold (48) — a run
    that never reached its threshold has no strain and says so there; right, the raw stress
    against punch displacement with each threshold marked, so that no run gives an empty
    picture.  ``bonds_path``: relative bond count and overlap against punch displacement /
    initial bed height, threshold points marked."""
    plt = pyplot()
    fig, (ax, axr) = plt.subplots(1, 2, figsize=(11, 4.2))
    missing = []
    for k, r in enumerate(results):
        lab = labels[k] if labels else r.config.get("preset", "")
        e = r.series["strain"]
        ok = np.isfinite(e)
        if np.any(ok):
            ax.plot(100 * e[ok], r.series["stress_Pa"][ok] / 1e6, color=f"C{k}", label=lab)
        else:
            missing.append(lab or f"run {k + 1}")
        u = r.series["displacement_m"] * 1e3
        axr.plot(u, r.series["stress_Pa"] / 1e6, color=f"C{k}", label=lab)
        th = r.summary.get("threshold_displacement_m")
        if th is not None and np.isfinite(th):
            i = int(np.argmax(ok))
            axr.plot([th * 1e3], [r.series["stress_Pa"][i] / 1e6], "o", color=f"C{k}")
        sig = r.config.get("threshold_stress_Pa")
        if sig:
            axr.axhline(sig / 1e6, color=f"C{k}", linestyle=":", lw=0.8)
    rules = sorted({threshold_text(r) for r in results})
    ax.set_xlabel(f"strain from the {' / '.join(rules)} threshold [%]")
    ax.set_ylabel("stress [MPa]")
    if missing:
        ax.text(0.5, 0.5, "threshold not reached:\n" + "\n".join(missing) + "\n(no strain; see the right panel)",
                transform=ax.transAxes, ha="center", va="center", fontsize=9)
    if len(missing) < len(results):
        ax.legend()
    axr.set_xlabel("punch displacement [mm]")
    axr.set_ylabel("stress [MPa] (dotted: threshold)")
    axr.legend()
    fig.tight_layout()
    out = [save_png(fig, stress_path)]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax2 = ax.twinx()
    for k, r in enumerate(results):
        u = r.series["displacement_m"]
        H0 = r.summary.get("initial_bed_height_m", 1.0)
        eng = u / H0                                       # engineering strain from the start
        lab = labels[k] if labels else r.config.get("preset", "")
        ax.plot(100 * eng, 100 * r.series["bonds_change_rel"], color=f"C{k}", label=f"{lab} bonds")
        ax2.plot(100 * eng, 100 * r.series["overlap_mean_rel"], "--", color=f"C{k}", label=f"{lab} overlap")
        th = r.summary.get("threshold_displacement_m")
        if th is not None and np.isfinite(th):
            ax.axvline(100 * th / H0, color=f"C{k}", linestyle=":", label=f"{lab} threshold ({threshold_text(r)})")
    ax.set_xlabel("punch displacement / initial bed height [%]")
    ax.set_ylabel("relative bond count change [%]")
    ax2.set_ylabel("mean overlap / largest diameter [%] (dashed)")
    ax.legend(loc="lower left", fontsize=7, framealpha=0.5)
    fig.tight_layout()
    out.append(save_png(fig, bonds_path))
    return out
