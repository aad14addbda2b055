"""The paper's quantitative claims, each judged against the reproduction: ``claims.json``.

Every claim is ``{"id", "claim", "expected", "value", "pass"}``: the paper's statement, the
criterion it is judged by (fixed here, before any run, and never adjusted to a result), the
reproduced number(s) and whether the criterion holds.  A claim the run cannot judge (e.g. no
measured data, or a ``--quick`` run too small for it) is reported with ``pass: false`` and a
value saying why.
"""
from __future__ import annotations

import math

import numpy as np

from ..analysis import fit_speed_force
from .aliasing import spectral_peaks
from .config import AR_LITERATURE, AR_REFERENCE, R_LITERATURE

__all__ = ["CLAIM_IDS", "evaluate", "energy_at"]

#: Claim ids, in the order of claims.json.
CLAIM_IDS = ("energy_conservation", "ar1_energy_constant", "ar2_energy_constant", "r1_loss_by_80", "r1_beating_plateau",
             "r2_continuous_decay", "r1_tail_frequency", "tail_wavenumber_pi_half", "r2_two_wavenumber_lines",
             "speed_force_one_sixth", "ar1_width_about_5", "width_grows_as_ratio_falls", "ar2_train_any_striker",
             "ar2_train_grows_with_striker", "aliasing_single_at_pi_half", "aliasing_pair_at_048pi",
             "measured_matches_numerical", "massratio_extrema", "massratio_reference_ar2_ar8")


def _r(x, nd=4):
    """Round a number for the JSON (NaN -> None)."""
    if x is None:
        return None
    x = float(x)
    return round(x, nd) if math.isfinite(x) else None


def energy_at(case_result, p):
    """Leading-pulse E/E0 with the window centred within one particle of ``p`` (NaN if never).

    The leading peak of a diatomic chain often sits on one sub-lattice only (R2: the heavy beads),
    so a single particle may never be the centre; the +-1 neighbourhood always holds a cell.
    """
    e = case_result["energy"]
    p_all = np.asarray(e["particle"])
    sel = np.abs(p_all - p) <= 1
    return float(np.mean(np.asarray(e["E_particle"])[sel])) if sel.any() else float("nan")


def _claim(cid, claim, expected, value, ok):
    return {"id": cid, "claim": claim, "expected": expected, "value": value, "pass": bool(ok)}


def _range(s, lo, hi):
    """The claim's particle range clipped to the chain (quick runs are shorter)."""
    return max(lo, s["energy_range"][0]), min(hi, s["energy_range"][1])


def evaluate(results) -> list:
    """Judge every claim of :data:`CLAIM_IDS` on ``results`` (the dict built by :func:`ldvkit.paper.run_paper`).

    Returns
    -------
    list of dict
    """
    s = results["settings"]
    cases = results["cases"]
    out = []
    a, b = _range(s, 20, 280)
    note = "" if (a, b) == (20, 280) else f" (quick run: particles {a}..{b})"

    # --- the integration itself (supplement I)
    errs = {c: cases[c]["energy_error"] for c in ("AR1", "R1", "AR2", "R2")}
    out.append(_claim("energy_conservation",
                      "RK4 at a 1e-7 s step conserves the total energy to about 0.004 % over the 20 ms runs "
                      "(supplement I).",
                      f"max |E(t) - E(0)| / E(0) <= 4e-5 in each of the four {s['n_beads']}-bead, "
                      f"{s['t_end_s'] * 1e3:g} ms runs ({s['method']}, dt = {s['dt_s']:g} s)",
                      {c: float(f"{v:.3g}") for c, v in errs.items()}, all(v <= 4e-5 for v in errs.values())))

    # --- Fig. 4 energies
    ps = np.arange(a, b + 1, 2)
    e1 = np.array([energy_at(cases["AR1"], p) for p in ps])
    out.append(_claim("ar1_energy_constant", "AR1 keeps nearly all of E0 in its leading pulse (Fig. 4).",
                      f"E/E0 >= 0.97 at every particle from {a} to {b}{note}",
                      {"min": _r(np.nanmin(e1)), "max": _r(np.nanmax(e1))}, np.all(e1 >= 0.97)))
    e2 = np.array([energy_at(cases["AR2"], p) for p in ps])
    out.append(_claim("ar2_energy_constant",
                      "AR2's leading-pulse energy is below 1 (trailing solitary waves) and constant (Fig. 4).",
                      f"max E/E0 < 1 and max - min <= 0.02 from particle {a} to {b}{note}",
                      {"min": _r(np.nanmin(e2)), "max": _r(np.nanmax(e2)), "spread": _r(np.nanmax(e2) - np.nanmin(e2))},
                      np.nanmax(e2) < 1 and np.nanmax(e2) - np.nanmin(e2) <= 0.02 and np.all(np.isfinite(e2))))
    r1 = cases["R1"]
    e80 = energy_at(r1, 80)
    out.append(_claim("r1_loss_by_80", "R1's primary pulse loses most (~80 %) of its energy within ~80 particles.",
                      "E/E0 at particle 80 <= 0.25 (9-particle window)", {"E_80": _r(e80)}, e80 <= 0.25))
    hi = min(280, s["energy_range"][1])
    ep = np.array([energy_at(r1, p) for p in range(100, hi + 1, 2)])
    change = energy_at(r1, hi) - energy_at(r1, 100)
    out.append(_claim("r1_beating_plateau",
                      "Once R1's beating packet forms, its energy stays nearly constant (little further shedding).",
                      f"|E(particle {hi}) - E(particle 100)| <= 0.05",
                      {"E_100": _r(energy_at(r1, 100)), f"E_{hi}": _r(energy_at(r1, hi)), "change": _r(change),
                       "spread_100_to_end": _r(np.nanmax(ep) - np.nanmin(ep))}, abs(change) <= 0.05))
    r2 = cases["R2"]
    p2 = np.arange(40, hi + 1, 20)
    e_r2 = np.array([energy_at(r2, p) for p in p2])
    dec = bool(np.all(np.diff(e_r2) < 0)) and np.all(np.isfinite(e_r2))
    out.append(_claim("r2_continuous_decay", "R2's primary pulse keeps losing energy to the tail.",
                      f"E/E0 at particles 40, 60, ..., {p2[-1]} strictly decreasing",
                      {"particles": p2.tolist(), "E": [_r(x) for x in e_r2]}, dec))

    # --- Fig. 3 spectra
    f_khz = cases["R1"]["tail"]["f_peak_hz"] * 1e-3
    out.append(_claim("r1_tail_frequency", "R1's wave tail carries a strong high-frequency component (~9 kHz).",
                      "peak of the mean frequency spectrum of particles 20..80 in 3..30 kHz within 2 kHz of 9 kHz",
                      {"f_peak_kHz": _r(f_khz, 3)}, abs(f_khz - 9.0) <= 2.0))
    kt = {}
    for case in ("R1", "R2"):
        tl = cases[case]["tail"]
        k, P = np.asarray(tl["k"]), np.asarray(tl["P_k_avg"])
        sel = (k >= 0.2 * np.pi) & (k <= np.pi)
        kt[case] = float(k[sel][np.argmax(P[sel])]) / np.pi if np.any(np.isfinite(P[sel])) else float("nan")
    out.append(_claim("tail_wavenumber_pi_half",
                      "In R1 and R2 the tail's energy goes to wavenumbers near pi/2 (two heavy-light pairs), mixed mode.",
                      "dominant wavenumber in [0.2 pi, pi] of the time-averaged mixed spectrum (pulse from particle 40 "
                      "to the wall) within 0.1 pi of pi/2, in both",
                      {"R1_k_over_pi": _r(kt["R1"]), "R2_k_over_pi": _r(kt["R2"])},
                      all(abs(v - 0.5) <= 0.1 for v in kt.values())))
    out.append(_r2_lines(cases["R2"], s["n_beads"]))

    # --- speed vs force (striker scan: leading pulses of different amplitude)
    st = results["striker"]
    F = np.array([d["lead_force_N"] for d in st["points"]])
    V = np.array([d["lead_speed_m_s"] for d in st["points"]])
    ok = np.isfinite(F) & np.isfinite(V)
    try:
        fit = fit_speed_force(F[ok], V[ok])
        expo = float(fit.exponent)
    except ValueError:
        expo = float("nan")
    out.append(_claim("speed_force_one_sixth", "The leading pulse's speed follows V ~ F_m^(1/6), as in a homogeneous chain.",
                      "power-law exponent of V against F_m of AR2's leading pulse over the striker masses of Fig. S7 "
                      "within 0.005 of 1/6",
                      {"exponent": _r(expo, 5), "n_points": int(ok.sum()),
                       "F_m_N": [_r(x, 2) for x in F[ok]], "V_m_s": [_r(x, 2) for x in V[ok]]},
                      abs(expo - 1 / 6) <= 0.005))

    # --- widths
    w = results["width"]
    sim_w = w["simulated"]
    w1 = next((d["width"] for d in sim_w if d["label"] == "AR1"), float("nan"))
    syn1 = next((d["width"] for d in w["synthetic"] if d["label"] == "AR1"), float("nan"))
    out.append(_claim("ar1_width_about_5", "AR1's solitary wave is slightly wider than 5 particle diameters.",
                      "simulated width (n + 1 at 0.1 % of the peak, mean over frames) in (5, 6)",
                      {"simulated": _r(w1, 3), "synthetic_experiment": _r(syn1, 3)}, 5.0 < w1 < 6.0))
    ws = [d["width"] for d in sim_w]
    labels = [d["label"] for d in sim_w]
    full = labels[:8] == [f"AR{i}" for i in range(1, 9)]
    grows = full and bool(np.all(np.diff(ws) > 0)) and ws[-1] >= 9.0
    out.append(_claim("width_grows_as_ratio_falls",
                      "The width grows from AR1 to AR8 as the mass ratio falls, toward ~10 diameters.",
                      "simulated widths strictly increasing from AR1 to AR8 and AR8's >= 9 particles",
                      {"labels": labels, "widths": [_r(x, 3) for x in ws],
                       **({} if full else {"why": "the run computed widths at fewer than 8 anti-resonances"})}, grows))

    # --- striker scan
    ratios = [d["striker_mass_ratio"] for d in st["points"]]
    counts = [d["n_pulses"] for d in st["points"]]
    out.append(_claim("ar2_train_any_striker",
                      "AR2 forms a train of solitary waves for every striker mass, even M0/M = 0.17 (below the light mass).",
                      "at least 2 pulses above 0.2 N at the measuring contact for every striker mass",
                      {"striker_mass_ratio": ratios, "n_pulses": counts}, min(counts) >= 2 and min(ratios) <= 0.17))
    lo_c = [c for r, c in zip(ratios, counts) if r <= 1]
    hi_c = [c for r, c in zip(ratios, counts) if r > 1]
    grow = bool(lo_c and hi_c and np.mean(hi_c) >= 2 * np.mean(lo_c))
    out.append(_claim("ar2_train_grows_with_striker",
                      "The number of pulses above 0.2 N grows substantially once M0/M > 1.",
                      "mean count for M0/M > 1 at least twice the mean count for M0/M <= 1",
                      {"mean_count_le_1": _r(np.mean(lo_c) if lo_c else float("nan"), 2),
                       "mean_count_gt_1": _r(np.mean(hi_c) if hi_c else float("nan"), 2)}, grow))

    # --- aliasing demonstrations
    for cid, key, target, text in (
            ("aliasing_single_at_pi_half", "pi_half", [0.5],
             "Two alternating profiles at wavenumber pi/2: one peak at pi/2 in the heavy, light and mixed FFTs (Fig. S5)."),
            ("aliasing_pair_at_048pi", "048pi", [0.48, 0.52],
             "Two alternating profiles at 0.48 pi: the pair 0.48 pi, 0.52 pi, symmetric about pi/2, in every FFT (Fig. S6).")):
        d = results["aliasing"][key]
        got = {m: [_r(x / np.pi, 4) for x in d[f"peaks_{m}"]] for m in ("heavy", "light", "mixed")}
        ok = all(len(v) == len(target) and all(abs(a_ - b_) <= 0.01 for a_, b_ in zip(v, target))
                 for v in got.values())
        out.append(_claim(cid, text, f"peaks in [0, pi] at {target} pi (+-0.01 pi) and no others, in each FFT",
                          {f"{m}_peaks_over_pi": v for m, v in got.items()}, ok))

    out.append(_measured_claim(results.get("measured") or {}, bool(results.get("measured_bundled"))))
    out.extend(_scan_claims(results["scan"]))
    return out


def _r2_lines(r2, n_beads):
    tl = r2["tail"]
    k, P = np.asarray(tl["k"]), np.asarray(tl["P_k_avg"])
    band = (k >= 0.3 * np.pi) & (k <= 0.7 * np.pi)
    pk = spectral_peaks(k[band], P[band], lo=0.3 * np.pi, hi=0.7 * np.pi, rel_height=0.1)
    bin_ = 2 * np.pi / n_beads
    value = {"peaks_over_pi": [_r(x / np.pi) for x in pk]}
    ok = False
    if pk.size >= 2:
        pw = np.interp(pk, k[band], P[band])
        two = np.sort(pk[np.argsort(pw)[-2:]])
        mid = 0.5 * (two[0] + two[1])
        sep = two[1] - two[0]
        value.update({"two_strongest_over_pi": [_r(x / np.pi) for x in two], "midpoint_over_pi": _r(mid / np.pi),
                      "separation_over_pi": _r(sep / np.pi)})
        ok = abs(mid - np.pi / 2) <= bin_ and sep >= 2 * bin_
    return _claim("r2_two_wavenumber_lines",
                  "R2's mixed-mode wavenumber spectrum shows two lines symmetric about pi/2 (heavy and light "
                  "oscillating at nearly the same wavenumber, slightly off pi/2).",
                  f"the two strongest peaks in [0.3 pi, 0.7 pi] of the time-averaged mixed spectrum: midpoint within one "
                  f"bin (2 pi/{n_beads}) of pi/2, separated by at least two bins", value, ok)


def _measured_claim(measured, bundled=False):
    per = {}
    ok_all = bool(measured)
    for case, m in measured.items():
        if not m:
            continue
        e, se = m["energy"], m["sim_energy"]
        t = np.asarray(e["t_s"])
        sim_e = np.interp(t, np.asarray(se["t_s"]), np.asarray(se["E"]), left=np.nan, right=np.nan)
        use = np.isfinite(e["mean"]) & np.isfinite(e["std"]) & (np.asarray(e["n"]) >= 2) & np.isfinite(sim_e)
        if not use.any():
            per[case] = {"n_times": 0}
            ok_all = False
            continue
        excess = np.abs(np.asarray(e["mean"])[use] - sim_e[use]) - np.asarray(e["std"])[use]
        within = excess <= 0.03
        per[case] = {"n_times": int(use.sum()), "fraction_within": _r(within.mean()),
                     "worst_excess": _r(excess.max()), "max_abs_diff": _r(np.max(np.abs(np.asarray(e["mean"])[use]
                                                                                      - sim_e[use])))}
        ok_all &= bool(within.all())
    if not per:
        per = {"why": "no measured data (sample_data folders or --measured DIR) could be processed"}
    elif bundled:
        per["source"] = ("bundled sample_data: synthetic experiments made from this simulator, so this checks the "
                         "measurement pipeline, not the paper's experiment")
    return _claim("measured_matches_numerical",
                  "The measured leading-pulse energies agree with the simulation of the experimental chains (Fig. 4 inset).",
                  "|measured mean - numerical| <= measured s.d. + 0.03 at every time with >= 2 repetitions, every case",
                  per, ok_all)


def _scan_claims(scan):
    loc = scan["located"]
    ar = [d["mass_ratio"] for d in loc["anti_resonances"]]
    rr = [d["mass_ratio"] for d in loc["resonances"]]
    ok = len(ar) >= 4 and len(rr) >= 2
    ok = ok and all(abs(a - b) <= 0.005 for a, b in zip(ar[:4], AR_LITERATURE))
    ok = ok and all(abs(a - b) <= 0.03 for a, b in zip(rr[:2], R_LITERATURE))
    first = _claim("massratio_extrema",
                   "Anti-resonances (no shedding) at mass ratios ~1, 0.3428, 0.1548, 0.0901; resonances ~0.59, 0.24.",
                   "the first four located anti-resonances within 0.005 of 1, 0.3428, 0.1548, 0.0901 and the first "
                   "two resonances within 0.03 of 0.59, 0.24",
                   {"anti_resonances": [_r(x, 5) for x in ar], "resonances": [_r(x, 4) for x in rr],
                    "n_points": int(np.isfinite(np.asarray(scan["kept_fraction"], dtype=float)).sum())}, ok)
    got = ar[1:8]
    rel = [abs(a - b) / b for a, b in zip(got, AR_REFERENCE)]
    ok2 = len(got) == 7 and all(r <= 0.005 for r in rel)
    second = _claim("massratio_reference_ar2_ar8",
                    "AR2..AR8 agree with an independent high-precision computation: 0.34285, 0.15475, 0.09013, "
                    "0.06150, 0.04536, 0.03448, 0.02711.",
                    "each of AR2..AR8 within 0.5 % (3 digits) of the reference",
                    {"located": [_r(x, 5) for x in got], "reference": list(AR_REFERENCE),
                     "relative_error": [_r(x, 5) for x in rel]}, ok2)
    return [first, second]
