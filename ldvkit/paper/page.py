"""``paper.html``: one self-contained page, each figure beside what the paper says and the claims it checks.

Built with the shared page helper (:class:`ldvkit._html.Page`): every string that
comes from data passes through its escaping, figures are embedded as data URIs, and its
Content-Security-Policy allows no network access.
"""
from __future__ import annotations

import json

from .._html import Page
from .config import AR_LITERATURE, AR_REFERENCE, R_LITERATURE
from .widths import analytic_width

__all__ = ["render_page", "SECTIONS"]

#: (figure, title, what the paper says, how ours is made, claim ids) in page order.
SECTIONS = (
    ("fig2_surface", "Fig. 2: surface maps",
     "AR2 forms a train of robust solitary pulses (three visible) carrying most of the energy in the first; R1's "
     "primary wave sheds a regular tail, and after ~80 particles three leading peaks form a beating packet; R2's "
     "pulse keeps shedding a tail that is regular just behind it (I) and irregular further back (II). The "
     "measured maps (d-f) corroborate; insets compare heavy-light-heavy velocity profiles.",
     "Numerical: 300-bead chains (quick: 150), 20 ms, RK4 at 1e-7 s, v0 = 0.94 m/s, first 150 particles shown; the "
     "insets zoom into the same maps. Measured: the shot folders (bundled sample_data or --measured) through the "
     "report pipeline (read, Hertz-onset alignment, Hertz-rescaled stitching); mean over repetitions. Traces: "
     "measured mean (dashed red) vs the simulation of the experimental chain (blue heavy, green light).",
     ()),
    ("fig3_spectra", "Fig. 3: frequency and wavenumber spectra",
     "AR2's energy stays at low frequencies; in R1 a strong high-frequency (~9 kHz) component appears while the "
     "pulse sheds (up to ~80 beads); in R2 the transfer goes on. In wavenumber, the resonances move energy from "
     "small wavenumbers to ~pi/2 (two heavy-light pairs); R2 shows two lines symmetric about pi/2.",
     "(a-c) periodogram (Hann) of each particle's velocity from the impact until the leading pulse reaches the "
     "wall, in dB re max (40 dB shown); (d-f) mixed (all "
     "particles) wavenumber spectrum of the whole chain at each time, one-sided 0..pi rad/particle; dotted line: "
     "the leading pulse reaches the wall (30 dB shown).",
     ("r1_tail_frequency", "tail_wavenumber_pi_half", "r2_two_wavenumber_lines")),
    ("fig4_energy", "Fig. 4: energy of the leading wave packet",
     "AR1 and AR2 transmit their energy efficiently and constantly (below 1 in AR2: trailing solitary waves); R1 "
     "loses ~80 % within ~80 particles, then the beating packet keeps its energy; R2 decays more slowly but "
     "continuously. Inset: measured (error bars: one s.d. over 5 tests) vs numerical.",
     "Energy of 7 particles (9 for R1) centred on the tracked leading velocity peak, normalized by E0 = 1/2 M0 v0^2 "
     "(supplement eq. S4), plotted against the particle the window is centred on; inset against time on the "
     "experimental chains.",
     ("energy_conservation", "ar1_energy_constant", "ar2_energy_constant", "r1_loss_by_80", "r1_beating_plateau",
      "r2_continuous_decay", "measured_matches_numerical")),
    ("figS5_aliasing", "Fig. S5: aliasing, two profiles at pi/2",
     "Two different profiles of identical wavenumber pi/2 mixed alternately: a single peak at pi/2 in the heavy, "
     "light and mixed FFTs.",
     "Heavy amplitude 0.3, light 1.0 with a phase shift of 0.7 rad, 200 particles; boxcar window, zero-padded FFTs "
     "of ldvkit.analysis.wavenumber_spectrum; peaks above 10 % of the maximum marked.",
     ("aliasing_single_at_pi_half",)),
    ("figS6_aliasing", "Fig. S6: aliasing, two profiles at 0.48 pi",
     "At a common wavenumber other than pi/2, double peaks symmetric about pi/2 appear.",
     "As Fig. S5, at 0.48 pi.", ("aliasing_pair_at_048pi",)),
    ("figS7_striker", "Fig. S7: AR2's solitary-wave train vs striker mass",
     "AR2 forms a train of solitary waves whatever the striker mass, even M0/M = 0.17; above M0/M = 1 the number "
     "of peaks above 0.2 N grows substantially.",
     "Sweep engine over M0/M (striker diameter = heavy diameter x (M0/M)^(1/3)), 300-bead AR2 chains (quick: 150); "
     "peaks above 0.2 N of the contact force at contact n/3 - n/3+1, counted until the wall reflection returns; "
     "(b) the first 100 particles at M0/M = 0.17.",
     ("ar2_train_any_striker", "ar2_train_grows_with_striker", "speed_force_one_sixth")),
    ("figS8_width", "Fig. S8: width of the solitary waves at AR1..AR8",
     "Analytic (Porter et al.), numerical and experimental widths: about 5 diameters at mass ratio 1, growing "
     "toward ~10 as the mass ratio goes to 0; AR1 slightly above 5.",
     "Curve: the long-wavelength width 4.97 sqrt(D), D = 4(1 - e + e^2)/(1 + e)^2, from the dimer's acoustic-branch "
     "dispersion relative to the homogeneous chain's (Nesterenko's cos^4 support 5 pi/sqrt(10) = 4.97 particles "
     "scaled by sqrt(D)); this is the formula drawn, derived here, not copied from Porter et al. (PRE 77, 015601 "
     "(2008); Physica D 238, 666 (2009)), whose text we could not consult. Squares: simulations (n + 1 particles "
     "above 0.1 % of the peak velocity, mean over frames) at the located anti-resonances. Circles: synthetic "
     "experiments (ldvkit synth folders of those chains, 40 beads, through the report pipeline), error bars one "
     "s.d. over repetitions; on measured data the threshold is raised to 3 noise sigmas where that is higher than "
     "0.1 % of the peak (ldvkit.analysis.solitary_wave_width), so their widths come out narrower than the "
     "noise-free simulation's.",
     ("ar1_width_about_5", "width_grows_as_ratio_falls")),
    ("fig_massratio_scan", "Beyond the paper: the mass-ratio scan",
     "Anti-resonances (no energy shed by the leading pulse) at mass ratios ~1, 0.3428, 0.1548, 0.0901; resonances "
     "(strongest shedding) at ~0.59, 0.24 (0.13, ...).",
     "Sweep engine over the mass ratio (log grid, refined twice around every extremum; quick: coarser), 136 beads, "
     "RKN4 at 1.25e-7 s: kept fraction E_lead(120)/E_lead(40), 11-particle window; extrema located by parabolas in "
     "log mass ratio. Anti-resonances: maxima that reach 1 (>= 0.99); resonances: the deepest minimum between two "
     "anti-resonances.",
     ("massratio_extrema", "massratio_reference_ar2_ar8")),
)


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (dict, list)):
        return json.dumps(v, separators=(", ", ": "))
    return str(v)


def _claims_table(page, claims):
    rows, classes = [], []
    for c in claims:
        rows.append([c["id"], c["claim"], c["expected"], _fmt(c["value"]), "yes" if c["pass"] else "NO"])
        classes.append(None if c["pass"] else "rejected")
    page.table(["id", "the paper says", "criterion", "reproduced value", "pass"], rows, row_classes=classes)


def render_page(results, claims, pngs, meta) -> str:
    """The whole ``paper.html`` document (a string)."""
    by_id = {c["id"]: c for c in claims}
    n_pass = sum(bool(c["pass"]) for c in claims)
    page = Page("ldvkit paper: Nonlinear low-to-high frequency energy cascades in diatomic granular crystals")
    page.h1("Reproduction: Nonlinear Low-to-High Frequency Energy Cascades in Diatomic Granular Crystals")
    page.p(f"Kim, Chaunsali, Xu, Jaworski, Yang, Kevrekidis, Vakakis (main text and supplement), regenerated by "
           f"ldvkit {meta['ldvkit_version']}: {n_pass} of {len(claims)} claims reproduced.", cls="meta")
    if meta["quick"]:
        page.note("This is a --quick run: shorter chains and coarser sweeps (see Settings). Claims a quick run cannot "
                  "reach are reported as not reproduced.")
    for n in meta["notes"]:
        page.note(n)
    page.section("claims", "Claims")
    page.p("Each claim of the paper with the criterion it is judged by (fixed before the run) and the reproduced "
           "value; a claim that does not reproduce is shown as such. The same list is in claims.json.")
    _claims_table(page, claims)
    for name, title, says, how, ids in SECTIONS:
        page.section(name, title)
        page.p("The paper: " + says)
        page.figure(pngs[name], f"{title}. How it is made: {how} Data: data.h5; code: ldvkit/paper/cases.py, "
                                f"widths.py, measured.py, ldvkit/sweep/metrics.py, ldvkit/paper/figures.py ({name}).",
                    alt=title, name=name)
        if ids:
            sub = [by_id[i] for i in ids if i in by_id]
            _claims_table(page, sub)
        if name == "fig_massratio_scan":
            _scan_table(page, results["scan"])
        if name == "figS8_width":
            _width_table(page, results["width"])
    page.section("settings", "Settings and provenance")
    page.table(["setting", "value"], [[k, _fmt(v)] for k, v in meta["settings"].items()])
    page.table(["item", "value"], [["engine", meta["engine"]], ["workers", meta["jobs"]],
                                   ["measured data", meta["measured_source"] or "none"],
                                   ["machine", meta["machine"]],
                                   ["timings (s)", _fmt(meta.get("timings_s", {}))]])
    return page.render()


def _scan_table(page, scan):
    loc = scan["located"]
    rows = []
    for i, d in enumerate(loc["anti_resonances"]):
        lit = AR_LITERATURE[i] if i < len(AR_LITERATURE) else None
        ref = AR_REFERENCE[i - 1] if 1 <= i <= len(AR_REFERENCE) else None
        rows.append([f"AR{i + 1}", f"{d['mass_ratio']:.5f}", f"{d['kept_fraction']:.7f}",
                     "—" if lit is None else f"{lit:g}", "—" if ref is None else f"{ref:g}"])
    for i, d in enumerate(loc["resonances"]):
        lit = R_LITERATURE[i] if i < len(R_LITERATURE) else None
        rows.append([f"R{i + 1}", f"{d['mass_ratio']:.4f}", f"{d['kept_fraction']:.5f}",
                     "—" if lit is None else f"~{lit:g}", "—"])
    page.table(["extremum", "mass ratio (located)", "kept fraction", "literature", "reference (5 digits)"], rows,
               numeric=(1, 2, 3, 4), caption=f"{len(scan['mass_ratio'])} points, {scan['engine']}")
    other = loc.get("other_extrema") or []
    if other:
        page.p("Other local extrema of the kept fraction (not counted as anti-resonances because they do not reach 1, "
               "or not the deepest minimum between two anti-resonances): "
               + "; ".join(f"{d['kind']} at {d['mass_ratio']:.4f} (kept {d['kept_fraction']:.3f})" for d in other))


def _width_table(page, width):
    rows = []
    syn = {d["label"]: d for d in width["synthetic"]}
    for d in width["simulated"]:
        y = syn.get(d["label"])
        rows.append([d["label"], f"{d['mass_ratio']:.5f}", f"{float(analytic_width(d['mass_ratio'])):.2f}",
                     f"{d['width']:.2f} ± {d['std']:.2f}",
                     "—" if y is None else f"{y['width']:.2f} ± {y['std_repetitions']:.2f}"])
    page.table(["", "mass ratio", "4.97 sqrt(D)", "simulation (mean ± s.d. over frames)",
                "synthetic experiment (mean ± s.d. over repetitions)"], rows, numeric=(1, 2))
