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


def spt_cross_sections(panels, path, slab: float, half_size: float):
    """Cross-sections of SPT granules through the punch axis (study Fig. 8), one panel each.

    ``panels``: [(title, snapshot, breaks), ...] — ``snapshot`` a final state (io.vtk.snapshot,
    user order), ``breaks`` {"position": (n, 3) m, "type": (n,) bond type ids} of the bonds
    broken up to it.  Drawn in the x–z plane through the granule's centre y_c: the spheres the
    plane cuts (their circle of section, coloured by material), every broken bond whose
    position at break lies within ``slab`` [m] of the plane (a dot, coloured by its type), and
    the plates; every panel spans ±``half_size`` [m] about the granule's centre (debris flung
    further is left out of the view)."""
    from ..granules.agglomerate import COATING_ID, TYPE_NAMES
    from ..granules.plot import BOND_COLORS, MATERIAL_COLORS, draw_section
    plt = pyplot()
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.9), squeeze=False)
    for ax, (title, snap, breaks) in zip(axes[0], panels):
        x, r, mat = snap["position"], snap["radius"], snap["material"]
        yc = float(np.median(x[:, 1]))
        xc = float(np.median(x[:, 0]))
        draw_section(ax, x[:, 0] - xc, x[:, 2], x[:, 1] - yc, r, mat)
        pos, typ = np.asarray(breaks["position"]).reshape(-1, 3), np.asarray(breaks["type"])
        near = np.abs(pos[:, 1] - yc) < slab
        for t in range(len(TYPE_NAMES)):
            sel = near & (typ == t)
            if np.any(sel):
                ax.plot((pos[sel, 0] - xc) * 1e3, pos[sel, 2] * 1e3, "o", ms=1.8, alpha=0.8, mew=0,
                        color=BOND_COLORS[t], label=f"broken {TYPE_NAMES[t]} bond")
        for kind, z in zip(snap["wall_kind"], snap["wall_position"]):
            ax.axhline(z[2] * 1e3, color="k", lw=1.5)
        zc = float(np.median(x[:, 2]))
        ax.set_xlim(-half_size * 1e3, half_size * 1e3)
        ax.set_ylim((zc - half_size) * 1e3, (zc + half_size) * 1e3)
        ax.set_aspect("equal")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("z [mm]")
        ax.set_title(title, fontsize=9)
        ax.plot([], [], "s", color=MATERIAL_COLORS[0], label="Poraver core")
        if np.any(mat == COATING_ID):
            ax.plot([], [], "s", color=MATERIAL_COLORS[COATING_ID], label="coating")
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7)
    fig.tight_layout()
    return save_png(fig, path)
