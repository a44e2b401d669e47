"""Result plots (PNG): SPT force–displacement with the experimental curve (study Fig. 7); MPT
stress–strain (Figs. 9/11); relative bond count and relative overlap against strain with the
threshold point marked (Figs. 10/12).  Several results can be overlaid."""
from __future__ import annotations

import numpy as np

from ..io.atomic import pyplot, save_png



def spt_plot(results, path, labels=None, experiment="auto"):
    """Force–displacement of SPT results with the study's averaged experimental curve:
    ``experiment`` "coated", "uncoated", None (no curve) or "auto" (uncoated for the uncoated
    preset, else coated)."""
    if experiment == "auto":
        experiment = "uncoated" if results and results[0].config.get("preset") == "uncoated" else "coated"
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, r in enumerate(results):
        u = r.series["displacement_m"] * 1e3
        ax.plot(u, r.series["punch_force_N"], label=(labels[k] if labels else f"{r.config.get('preset', '')} sim"))
        cp = r.summary.get("crushing_displacement_m")
        if cp is not None and np.isfinite(cp):
            ax.plot([cp * 1e3], [r.summary["crushing_force_N"]], "o", color="C%d" % k)
    if experiment:                          # the shipped averaged curve (theory.md, section 10)
        from ..data.curves import curve
        c = curve(experiment)
        ax.plot(c.displacement_m * 1e3, c.force_N, "k--", label=f"experiment ({experiment} avg.)")
    ax.set_xlabel("punch displacement [mm]")
    ax.set_ylabel("punch force [N]")
    ax.legend()
    fig.tight_layout()
    return save_png(fig, path)


def mpt_plots(results, stress_path, bonds_path, labels=None):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for k, r in enumerate(results):
        e = r.series["strain"]
        ok = np.isfinite(e)
        ax.plot(100 * e[ok], r.series["stress_Pa"][ok] / 1e6, label=labels[k] if labels else r.config.get("preset", ""))
    thr = results[0].config.get("threshold_N", 1e3) if results else 1e3
    ax.set_xlabel(f"strain from the {thr:g} N threshold [%]")
    ax.set_ylabel("stress [MPa]")
    ax.legend()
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
            thr = r.config.get("threshold_N", 1e3)
            ax.axvline(100 * th / H0, color=f"C{k}", linestyle=":", label=f"{lab} threshold ({thr:g} N)")
    ax.set_xlabel("punch displacement / initial bed height [%]")
    ax.set_ylabel("relative bond count change [%]")
    ax2.set_ylabel("mean overlap / largest diameter [%] (dashed)")
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    out.append(save_png(fig, bonds_path))
    return out
