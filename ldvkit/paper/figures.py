"""The reproduction's figures: our renderings of what the paper shows, one function per figure.

Each function takes the arrays the figure shows (the same ones ``data.h5`` stores) and returns
PNG bytes.  Colour maps and axes come from the public :mod:`ldvkit.plot` helpers
(:func:`~ldvkit.plot.spectrum_map`, :func:`~ldvkit.plot.paper_style`, ...).
"""
from __future__ import annotations

import numpy as np
from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

from .. import plot
from ..defaults import PAPER_DPI, V0_M_S

__all__ = ["FIGURES", "fig2_surface", "fig3_spectra", "fig4_energy", "fig_aliasing", "figS7_striker",
           "figS8_width", "fig_massratio_scan"]

#: Figure names (``OUT/figures/NAME.png``) in page order.
FIGURES = ("fig2_surface", "fig3_spectra", "fig4_energy", "figS5_aliasing", "figS6_aliasing", "figS7_striker",
           "figS8_width", "fig_massratio_scan")

DPI = PAPER_DPI
CASE_COLOURS = {"AR1": "#1f4e9e", "AR2": "#2a9d3f", "R1": "#c0392b", "R2": "#8e44ad"}
PI_TICKS = ([0, np.pi / 4, np.pi / 2, 3 * np.pi / 4, np.pi], ["0", r"$\pi/4$", r"$\pi/2$", r"$3\pi/4$", r"$\pi$"])


def _vel_map(ax, t_s, particles, v, title, *, colorbar=True, vmax=None):
    v = np.asarray(v, dtype=float)
    top = float(np.nanpercentile(v, 99.8)) if vmax is None else vmax
    mesh_ax = plot.spectrum_map(np.asarray(t_s) * 1e3, particles, v, ax=ax, xlabel="time (ms)",
                                ylabel="particle number", log=False, cmap="viridis", colorbar=False, title=title)
    im = mesh_ax.get_images()[0] if mesh_ax.get_images() else mesh_ax.collections[0]
    im.set_clim(0.0, top if top > 0 else 1.0)
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label="velocity (m/s)", pad=0.02, extend="both")
    return im


def fig2_surface(numerical, insets, measured):
    """Fig. 2: numerical maps (a-c) with insets, measured maps (d-f) and heavy-light-heavy traces.

    Parameters
    ----------
    numerical, insets : dict case -> {"t_s", "particles", "v"}
        For AR2, R1, R2.
    measured : dict case -> {"map": {...}, "triplet": {...}} or None
    """
    cases = ("AR2", "R1", "R2")
    with plot.paper_style():
        fig = plot.new_figure(11.0, 11.5, dpi=DPI)
        gs = fig.add_gridspec(4, 3, height_ratios=[1.3, 0.9, 1.0, 1.1])
        for j, case in enumerate(cases):
            d = numerical[case]
            ax = fig.add_subplot(gs[0, j])
            _vel_map(ax, d["t_s"], d["particles"], d["v"], f"({'abc'[j]}) {case}, numerical, {len(d['particles'])} "
                     "particles shown")
            ins = insets[case]
            ax = fig.add_subplot(gs[1, j])
            what = {"AR2": "solitary-wave train", "R1": "beating packet after ~80 particles",
                    "R2": "tail: regular (I), irregular (II)"}[case]
            _vel_map(ax, ins["t_s"], ins["particles"], ins["v"], f"inset {case}: {what}", vmax=None)
            if case == "R2":
                _mark_tail_regions(ax, ins)
            if measured and measured.get(case):
                m = measured[case]["map"]
                ax = fig.add_subplot(gs[2, j])
                _vel_map(ax, m["t_s"], m["particles"], m["v"], f"({'def'[j]}) {case}, measured (mean of "
                         f"{measured[case]['n_rep']} repetitions)")
                _triplet(fig.add_subplot(gs[3, j]), measured[case]["triplet"], case)
        return plot.figure_png(fig)


def _mark_tail_regions(ax, ins):
    """Label the regular tail (I, just behind the leading pulse) and the irregular one (II) on R2's inset."""
    t = np.asarray(ins["t_s"]) * 1e3
    p = np.asarray(ins["particles"])
    lead = int(ins["lead_particle"])
    tx = t[-1] - 0.06 * (t[-1] - t[0])
    ax.annotate("I", (tx, lead - 25), color="w", fontsize=11, fontweight="bold", ha="center")
    ax.annotate("II", (tx, max(p[0] + 4, lead - 110)), color="w", fontsize=11, fontweight="bold", ha="center")


def _triplet(ax, tr, case):
    """Three successive particles (heavy-light-heavy), numerical solid and measured dashed, offset vertically."""
    t = np.asarray(tr["t_s"]) * 1e3
    ts = np.asarray(tr["sim_t_s"]) * 1e3
    offs = 0.0
    step = 1.1 * max(np.nanmax(np.abs(tr[f"sim_{k}"])) for k in range(3))
    for k in range(3):
        colour = plot.SIM_HEAVY if tr[f"heavy_{k}"] else plot.SIM_LIGHT
        ax.plot(ts, tr[f"sim_{k}"] + offs, color=colour, lw=1.1,
                label="numerical (heavy)" if k == 0 else ("numerical (light)" if k == 1 else None))
        ax.plot(t, tr[f"measured_{k}"] + offs, color=plot.MEASURED, ls="--", lw=1.0,
                label="measured" if k == 0 else None)
        ax.text(t[-1], offs + 0.05 * step, f"particle {tr['first'] + k}", ha="right", fontsize=7)
        offs += step
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("velocity (m/s), offset")
    ax.set_title(f"{case}: heavy-light-heavy, measured vs numerical", fontsize=8)
    ax.legend(loc="upper left", fontsize=7)
    ax.set_xlim(t[0], t[-1])


def fig3_spectra(freq, wavenumber):
    """Fig. 3: frequency spectra per particle (a-c) and mixed wavenumber spectra over time (d-f)."""
    cases = ("AR2", "R1", "R2")
    with plot.paper_style():
        fig = plot.new_figure(11.0, 6.8, dpi=DPI)
        gs = fig.add_gridspec(2, 3)
        for j, case in enumerate(cases):
            d = freq[case]
            ax = fig.add_subplot(gs[0, j])
            plot.spectrum_map(d["particles"], np.asarray(d["f_hz"]) * 1e-3, np.asarray(d["P"], dtype=float).T, ax=ax,
                              xlabel="particle number", ylabel="frequency (kHz)", dynamic_range_db=40,
                              title=f"({'abc'[j]}) {case}: frequency spectrum per particle", colorbar=j == 2)
            w = wavenumber[case]
            ax = fig.add_subplot(gs[1, j])
            plot.spectrum_map(np.asarray(w["t_s"]) * 1e3, w["k"], np.asarray(w["P"], dtype=float), ax=ax,
                              xlabel="time (ms)", ylabel="wavenumber (rad/particle)", dynamic_range_db=30,
                              title=f"({'def'[j]}) {case}: wavenumber spectrum (mixed)", colorbar=j == 2)
            ax.set_yticks(*PI_TICKS)
            ax.axvline(w["t_wall_s"] * 1e3, color="w", lw=0.6, ls=":")
        return plot.figure_png(fig)


def fig4_energy(numerical, measured, n_beads):
    """Fig. 4: leading-pulse energy vs particle (AR1, AR2, R1, R2); inset: measured vs numerical vs time.

    Parameters
    ----------
    numerical : dict case -> {"particle", "E_particle", "window"}
    measured : dict case -> {"energy": {t_s, mean, std, n}, "sim_energy": {t_s, E}} or None
    n_beads : int
    """
    with plot.paper_style():
        fig = plot.new_figure(10.0, 4.4, dpi=DPI)
        gs = fig.add_gridspec(1, 2, width_ratios=[2.1, 1])
        ax = fig.add_subplot(gs[0, 0])
        for case in ("AR1", "AR2", "R1", "R2"):
            d = numerical[case]
            ax.plot(d["particle"], d["E_particle"], color=CASE_COLOURS[case], lw=1.3,
                    label=f"{case} ({d['window']}-particle window)")
        ax.set_xlabel("particle number (leading peak)")
        ax.set_ylabel(r"leading-pulse energy $E/E_0$")
        ax.set_xlim(0, n_beads)
        ax.set_ylim(0, 1.08)
        ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
        ax.legend(loc="lower left", fontsize=7)
        ax.set_title(f"numerical, {n_beads} beads, v0 = {V0_M_S:g} m/s", fontsize=8)
        if measured:
            ins = fig.add_subplot(gs[0, 1])      # the paper's inset, drawn beside the main panel
            for case, m in measured.items():
                if not m:
                    continue
                e = m["energy"]
                t = np.asarray(e["t_s"]) * 1e3
                ok = np.isfinite(e["mean"])
                idx = np.flatnonzero(ok)
                pick = idx[np.unique(np.linspace(0, idx.size - 1, min(14, idx.size)).round().astype(int))] \
                    if idx.size else idx
                ins.errorbar(t[pick], np.asarray(e["mean"])[pick], yerr=np.asarray(e["std"])[pick], fmt="o", ms=2.5,
                             color=CASE_COLOURS[case], capsize=1.5, elinewidth=0.7, lw=0)
                se = m["sim_energy"]
                ins.plot(np.asarray(se["t_s"]) * 1e3, se["E"], color=CASE_COLOURS[case], lw=0.9)
            ins.set_xlabel("time (ms)")
            ins.set_ylabel(r"$E/E_0$")
            ins.set_ylim(0, 1.1)
            ins.set_title("inset: experimental chains, measured (dots, ±1 s.d.)\nvs numerical (lines)", fontsize=8)
        return plot.figure_png(fig)


def fig_aliasing(d, label):
    """Figs. S5/S6: heavy (a, b), light (c, d) and mixed (e, f) profiles and their FFTs."""
    with plot.paper_style():
        fig = plot.new_figure(7.5, 7.0, dpi=DPI)
        gs = fig.add_gridspec(3, 2, width_ratios=[1.3, 1])
        n = d["n"]
        show = n <= d["x_fine"][-1]
        rows = (("heavy", d["heavy"], d["heavy_fine"], d["k_heavy"], d["P_heavy"], d["peaks_heavy"], 2),
                ("light", ~d["heavy"], d["light_fine"], d["k_light"], d["P_light"], d["peaks_light"], 2),
                ("mixed", np.ones_like(d["heavy"]), None, d["k_mixed"], d["P_mixed"], d["peaks_mixed"], 1))
        for r, (name, mask, fine, k, P, peaks, a) in enumerate(rows):
            ax = fig.add_subplot(gs[r, 0])
            if fine is not None:
                ax.plot(d["x_fine"], fine, color=plot.MEASURED, lw=1.0, label="continuous")
            sel = mask & show
            ax.plot(n[sel], d["mixed"][sel], "o", ms=3.5, mfc="none", color=plot.SIM_HEAVY, label="particles")
            if name == "mixed":
                ax.plot(n[show], d["mixed"][show], color="0.6", lw=0.6)
            ax.set_xlabel("particle index n")
            ax.set_ylabel("velocity (arb.)")
            ax.set_title(f"({'ace'[r]}) {name} profile", loc="left", fontsize=8)
            if r == 0:
                ax.legend(loc="upper right", fontsize=7)
            ax = fig.add_subplot(gs[r, 1])
            Pn = np.asarray(P) / np.max(P)
            ax.plot(k, Pn, color="k", lw=1.0)
            for kp in peaks:
                ax.axvline(kp, color=plot.MEASURED, lw=0.6, ls="--")
            ax.set_xlim(0, 2 * np.pi / a)
            ticks = np.arange(0, 2 * np.pi / a + 1e-9, np.pi / 2)
            ax.set_xticks(ticks, [["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"][int(round(x / (np.pi / 2)))]
                                  for x in ticks])
            ax.set_xlabel("wavenumber (rad/particle)")
            ax.set_ylabel("power (norm.)")
            txt = ", ".join(f"{kp / np.pi:.3g}" for kp in peaks)
            ax.set_title(f"({'bdf'[r]}) FFT, peaks in [0, π]: {txt} π", loc="left", fontsize=8)
        fig.suptitle(f"two alternating profiles at wavenumber {label}", fontsize=9)
        return plot.figure_png(fig)


def figS7_striker(ratios, peaks, surface, contact, threshold_N=0.2):
    """Fig. S7: (a) peak forces (> 0.2 N) of every pulse of AR2's train vs M0/M; (b) map at M0/M = 0.17."""
    with plot.paper_style():
        fig = plot.new_figure(10.0, 4.0, dpi=DPI)
        gs = fig.add_gridspec(1, 2, width_ratios=[1, 1.2])
        ax = fig.add_subplot(gs[0, 0])
        for r, pk in zip(ratios, peaks):
            pk = np.asarray(pk, dtype=float)
            ax.plot(np.full(pk.size, r), pk, "o", ms=3, mfc="none", color=CASE_COLOURS["AR2"])
        ax.set_yscale("log")
        ax.set_xscale("log")
        ax.xaxis.set_major_locator(FixedLocator([0.2, 0.5, 1, 2, 4]))
        ax.xaxis.set_major_formatter(ScalarFormatter())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.axhline(threshold_N, color="0.5", lw=0.6, ls=":")
        ax.axvline(1.0, color="0.5", lw=0.6, ls=":")
        ax.set_xlabel(r"striker mass ratio $M_0/M$")
        ax.set_ylabel("peak contact force (N)")
        ax.set_title(f"(a) AR2, contact {contact}-{contact + 1}, pulses > {threshold_N} N before the wall "
                     "reflection", fontsize=8, loc="left")
        ax = fig.add_subplot(gs[0, 1])
        _vel_map(ax, surface["t_s"], surface["particles"], surface["v"],
                 f"(b) AR2 struck with M0/M = {surface['striker_mass_ratio']:g}")
        return plot.figure_png(fig)


def figS8_width(analytic, simulated, synthetic):
    """Fig. S8: solitary-wave width vs mass ratio at AR1..AR8: analytic curve, simulations, synthetic experiments.

    Parameters
    ----------
    analytic : dict {"mass_ratio", "width", "formula"}
    simulated, synthetic : list of dict {"label", "mass_ratio", "width", ...}
    """
    with plot.paper_style():
        fig = plot.new_figure(7.0, 4.4, dpi=DPI)
        ax = fig.add_subplot()
        ax.plot(analytic["mass_ratio"], analytic["width"], color=plot.SIM_HEAVY, lw=1.4,
                label=analytic["formula"] + " (derived in ldvkit.paper.widths.analytic_width)")
        if simulated:
            ax.plot([d["mass_ratio"] for d in simulated], [d["width"] for d in simulated], "s", color=plot.SIM_LIGHT,
                    ms=6, label="simulation (n + 1 at 0.1 % of the peak, mean over frames)")
            for d in simulated:
                ax.annotate(d["label"], (d["mass_ratio"], d["width"]), textcoords="offset points", xytext=(0, 7),
                            fontsize=6, ha="center")
        if synthetic:
            ax.errorbar([d["mass_ratio"] for d in synthetic], [d["width"] for d in synthetic],
                        yerr=[d["std_repetitions"] if np.isfinite(d["std_repetitions"]) else 0 for d in synthetic],
                        fmt="o", mfc="none", color=plot.MEASURED, capsize=2, ms=6,
                        label="synthetic experiments via the report pipeline (±1 s.d. over repetitions)")
        ax.set_xscale("log")
        ax.set_xlabel("mass ratio m/M")
        ax.set_ylabel("solitary-wave width (particles)")
        ax.set_ylim(0, 12)
        ax.legend(loc="lower left", fontsize=7)
        return plot.figure_png(fig)


def fig_massratio_scan(x, y, located, literature_ar, literature_r, reference_ar, particles):
    """Kept fraction E_lead(P2)/E_lead(P1) vs mass ratio, located extrema marked against literature values."""
    with plot.paper_style():
        fig = plot.new_figure(8.0, 4.8, dpi=DPI)
        gs = fig.add_gridspec(2, 1, height_ratios=[2.2, 1])
        for r in range(2):
            ax = fig.add_subplot(gs[r, 0])
            ax.plot(x, y, ".-", color="k", lw=0.7, ms=2.5, label="scan")
            for v in literature_ar:
                ax.axvline(v, color=plot.SIM_LIGHT, lw=0.7, ls="--")
            for v in reference_ar:
                ax.axvline(v, color=plot.SIM_LIGHT, lw=0.4, ls=":")
            for v in literature_r:
                ax.axvline(v, color=plot.MEASURED, lw=0.7, ls="--")
            ar = located["anti_resonances"]
            rr = located["resonances"]
            ax.plot([d["mass_ratio"] for d in ar], [d["kept_fraction"] for d in ar], "^", color=plot.SIM_LIGHT,
                    ms=6, label="anti-resonances (located)")
            ax.plot([d["mass_ratio"] for d in rr], [d["kept_fraction"] for d in rr], "v", color=plot.MEASURED,
                    ms=6, label="resonances (located)")
            ax.set_xscale("log")
            if r == 0:
                for i, d in enumerate(ar):
                    ax.annotate(f"AR{i + 1}\n{d['mass_ratio']:.4g}", (d["mass_ratio"], d["kept_fraction"]),
                                textcoords="offset points", xytext=(0, 6), fontsize=6, ha="center")
                for i, d in enumerate(rr):
                    ax.annotate(f"R{i + 1} {d['mass_ratio']:.3g}", (d["mass_ratio"], d["kept_fraction"]),
                                textcoords="offset points", xytext=(0, -12), fontsize=6, ha="center")
                ax.set_ylabel(f"$E_{{lead}}({particles[1]})/E_{{lead}}({particles[0]})$")
                ax.set_ylim(min(0.0, np.nanmin(y) - 0.05), 1.12)
                ax.legend(loc="lower left", fontsize=7)
                ax.set_title("dashed: literature anti-resonances (green) 1, 0.3428, 0.1548, 0.0901 and resonances (red) "
                             "0.59, 0.24; dotted: reference AR2..AR8", fontsize=7)
            else:
                ax.set_ylim(0.9985, 1.0003)
                ax.set_xlim(x[0] * 0.97, 0.2)
                ax.set_ylabel("zoom")
                ax.set_xlabel("mass ratio m/M")
        return plot.figure_png(fig)
