"""fit.html: one self-contained page (figures embedded as PNG data URIs, every text from files escaped)."""
from __future__ import annotations

import io as _io

import numpy as np

from .._html import Page
from . import engine as _engine

__all__ = ["render"]


def _pyplot(agg: bool = False):
    """matplotlib's pyplot; ``agg``: on the Agg backend first (``matplotlib.use("Agg", force=False)``)."""
    import matplotlib    # lazy: matplotlib only when the page is drawn (the fit's pool workers import ldvkit.fit)
    if agg:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt    # lazy: see above
    return plt


def _png(fig) -> bytes:
    plt = _pyplot()
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _diameter_words(doc) -> str:
    tol = doc["options"]["diameter_tol_mm"]
    if tol <= 0:
        return "the beads' diameters taken as exact (--diameter-tol-mm 0)"
    return f"diameters: each bead's own within +- {tol:g} mm, propagated to first order and added in quadrature"


def _fmt(x, digits=5):
    if x is None:
        return "\u2014"
    try:
        return f"{float(x):.{digits}g}"
    except (TypeError, ValueError):
        return str(x)


def _trace_figure(problem, data, res, lossless_pred):
    plt = _pyplot()
    pred = problem.d - res["residuals"] / problem.w
    offs = np.concatenate([[0], np.cumsum(np.bincount(problem.trace, minlength=problem.tr_folder.size))])
    first = [j for j in range(problem.tr_folder.size) if problem.tr_folder[j] == 0]
    parts = sorted({int(problem.tr_particle[j]) for j in first})
    show = sorted({parts[0], parts[len(parts) // 2], parts[-1]})
    fig, axes = plt.subplots(1, len(show), figsize=(4 * len(show), 3), squeeze=False)
    for ax, p in zip(axes[0], show):
        j = next(j for j in first if problem.tr_particle[j] == p)
        s = slice(offs[j], offs[j + 1])
        t = problem.t[s] * 1e3
        ax.plot(t, problem.d[s], ".", ms=2, color="0.4", label="measured")
        ax.plot(t, lossless_pred[s], "--", color="tab:blue", label="lossless")
        ax.plot(t, pred[s], "-", color="tab:red", label=f"fitted {problem.law}")
        ax.set_title(f"particle {p} (v0 = {problem.tr_v0[j]:.3g} m/s)")
        ax.set_xlabel("t (ms)")
    axes[0][0].set_ylabel("v (m/s)")
    axes[0][0].legend(fontsize=7)
    return _png(fig)


def _peak_figure(problem, res, lossless_pred):
    plt = _pyplot()
    pred = problem.d - res["residuals"] / problem.w
    fig, ax = plt.subplots(figsize=(6, 3.2))
    n_tr = problem.tr_folder.size
    offs = np.concatenate([[0], np.cumsum(np.bincount(problem.trace, minlength=n_tr))])
    for g, grp in enumerate(problem.groups):
        sel = [j for j in range(n_tr) if problem.tr_group[j] == g]
        if not sel:
            continue
        parts = sorted({int(problem.tr_particle[j]) for j in sel})
        rows = {p: ([], [], []) for p in parts}
        for j in sel:
            s = slice(offs[j], offs[j + 1])
            v0 = problem.tr_v0[j]
            rows[int(problem.tr_particle[j])][0].append(np.max(problem.d[s]) / v0)
            rows[int(problem.tr_particle[j])][1].append(np.max(pred[s]) / v0)
            rows[int(problem.tr_particle[j])][2].append(np.max(lossless_pred[s]) / v0)
        m = np.array([np.mean(rows[p][0]) for p in parts])
        e = np.array([np.std(rows[p][0], ddof=1) if len(rows[p][0]) > 1 else 0 for p in parts])
        line = ax.plot(parts, m, "o", ms=3, label=f"measured {grp['label']}")[0]
        ax.fill_between(parts, m - e, m + e, color=line.get_color(), alpha=0.2)
        ax.plot(parts, [np.mean(rows[p][1]) for p in parts], "-", color=line.get_color())
        ax.plot(parts, [np.mean(rows[p][2]) for p in parts], ":", color=line.get_color())
    ax.set_xlabel("particle")
    ax.set_ylabel("leading peak / v0")
    ax.set_title("leading peak: measured (band: std over repetitions), fitted (line), lossless (dotted)")
    ax.legend(fontsize=7)
    return _png(fig)


def _energy_figure(budget):
    plt = _pyplot()
    p = np.array(budget["particles"])
    fig, ax = plt.subplots(figsize=(6, 3.2))
    m = np.array([np.nan if x is None else x for x in budget["measured"]["mean"]], dtype=float)
    lo = np.array([np.nan if x is None else x for x in budget["measured"]["ci95"][0]], dtype=float)
    hi = np.array([np.nan if x is None else x for x in budget["measured"]["ci95"][1]], dtype=float)
    ax.plot(p, m, "o", ms=3, color="0.3", label="measured (95 % band of the mean)")
    ax.fill_between(p, lo, hi, color="0.5", alpha=0.3)
    ax.plot(p, budget["lossless"]["value"], "--", color="tab:blue", label="lossless")
    f = np.array(budget["fitted"]["value"], dtype=float)
    ax.plot(p, f, "-", color="tab:red", label="fitted")
    ax.fill_between(p, np.array(budget["fitted"]["ci95"][0], dtype=float),
                    np.array(budget["fitted"]["ci95"][1], dtype=float), color="tab:red", alpha=0.25)
    ax.set_xlabel("particle")
    ax.set_ylabel("leading-pulse energy / E0")
    ax.legend(fontsize=7)
    return _png(fig)


def _stack_figure(budgets):
    plt = _pyplot()
    names = list(budgets)
    fig, axes = plt.subplots(1, len(names), figsize=(3.6 * len(names), 3), squeeze=False, sharey=True)
    for ax, name in zip(axes[0], names):
        b = budgets[name]
        p = np.array(b["particles"])
        f = np.array(b["fitted"]["value"], dtype=float)
        d = np.array(b["dissipation"]["value"], dtype=float)
        r = np.array(b["redistribution"]["value"], dtype=float)
        ax.stackplot(p, f, d, r, labels=["in the leading pulse", "dissipated", "redistributed"],
                     colors=["tab:green", "tab:red", "tab:blue"], alpha=0.7)
        ax.set_title(name)
        ax.set_xlabel("particle")
        ax.set_ylim(0, 1.05)
    axes[0][0].set_ylabel("fraction of E0")
    axes[0][0].legend(fontsize=7, loc="lower left")
    return _png(fig)


def _restitution_figure(entries):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.2))
    for name, e in entries.items():
        r = e.get("restitution")
        if not r:
            continue
        line = ax.plot(r["v_m_s"], r["e"], "-o", ms=3, label=name)[0]
        ax.fill_between(r["v_m_s"], r["ci95"][0], r["ci95"][1], color=line.get_color(), alpha=0.25)
    ax.set_xscale("log")
    ax.set_xlabel("impact speed v (m/s)")
    ax.set_ylabel("restitution e")
    ax.set_title("fitted laws' e(v), two heavy beads (95 % band)")
    ax.legend(fontsize=7)
    return _png(fig)


def _residual_figure(problem, res):
    plt = _pyplot()
    r = res["residuals"]
    fig, axes = plt.subplots(1, 2, figsize=(9, 3))
    axes[0].plot(problem.t * 1e3, r, ",", color="0.3")
    axes[0].set_xlabel("t (ms)")
    axes[0].set_ylabel("(measured - fitted) / sigma")
    x = np.linspace(-5, 5, 201)
    axes[1].hist(np.clip(r, -6, 6), bins=80, density=True, color="0.6")
    axes[1].plot(x, np.exp(-x ** 2 / 2) / np.sqrt(2 * np.pi), color="tab:red", label="unit normal")
    axes[1].set_xlabel("normalized residual")
    axes[1].legend(fontsize=7)
    return _png(fig)


def render(doc, data, problems, results, fitted_sims) -> str:
    """The HTML page of a fit (``doc`` is fit.json's content)."""
    _pyplot(agg=True)
    best = doc["best_law"]
    pb, res = problems[best], results[best]
    page = Page("ldvkit fit")
    page.h1("ldvkit fit: " + ", ".join(f["label"] for f in doc["folders"]))
    page.p(f"{doc['data']['n_traces']} traces, {doc['data']['n_points']} samples. Window: {doc['data']['window']}. "
           f"Weights: {doc['data']['weights']}. {doc['data']['v0']}.")
    for w in doc["warnings"]:
        page.note(w)
    for n in doc["notes"]:
        page.note(n)
    page.section("parameters", "Fitted parameters")
    rows = []
    for name, e in doc["laws"].items():
        for k, v in e["parameters"].items():
            part = e["stderr_parts"][k]
            rows.append([name, k, _fmt(v["value"]), _fmt(v["stderr"], 3), _fmt(part["statistical"], 3),
                         _fmt(part["diameter"], 3), f"[{_fmt(v['ci95'][0])}, {_fmt(v['ci95'][1])}]", v["unit"]])
    page.table(["law", "parameter", "value", "stderr", "of which statistical", "of which diameters",
                "95 % interval", "unit"], rows, numeric=(2, 3, 4, 5),
               caption=f"stderr: {doc['data']['stderr']}; {_diameter_words(doc)}")
    page.table(["law", "chi2 reduced", "points", "AIC", "converged", "message"],
               [[n, _fmt(e["chi2_reduced"]), e["n_points"], _fmt(e["aic"], 8), e["converged"], e["message"]]
                for n, e in doc["laws"].items()], numeric=(1, 2, 3),
               caption=f"best law (lowest AIC): {best}")
    lossless_pred = _engine.evaluate(pb, [res["x"]], lossless=True)[0] * 1.0
    page.section("traces", "Measured, fitted and lossless traces")
    page.figure(_trace_figure(pb, data, res, lossless_pred), f"leading-pulse windows at three particles ({best})")
    page.figure(_peak_figure(pb, res, lossless_pred), "leading peak against particle number")
    page.section("budget", "Energy budget")
    b = doc["energy_budget"]
    page.p(f"{b['folder']} at v0 = {b['v0_m_s']:g} m/s: leading-pulse energy / E0 when each particle's leading "
           "peak passes; redistribution = 1 - lossless, dissipation = lossless - fitted.")
    if b.get("measured_note"):
        page.note(b["measured_note"])
    page.figure(_energy_figure(b), f"leading-pulse energy against particle ({best})")
    page.figure(_stack_figure(doc["energy_budget_by_law"]), "budget: what stays in the leading pulse, what is "
                "dissipated, what is redistributed (the laws side by side)")
    dep = doc.get("budget_law_dependence")
    if dep and dep.get("relative_spread") is not None:
        page.p(f"Dependence on the law at particle {dep['particle']} of {dep['folder']}: dissipation "
               + ", ".join(f"{n} {_fmt(v, 4)}" for n, v in dep["dissipation"].items())
               + f"; spread (max - min) / mean = {100 * dep['relative_spread']:.1f} %.")
    rows = []
    for name, bb in doc["energy_budget_by_law"].items():
        for j, p in enumerate(bb["particles"]):
            rows.append([name, p, _fmt(bb["measured"]["mean"][j], 4), _fmt(bb["lossless"]["value"][j], 4),
                         _fmt(bb["fitted"]["value"][j], 4), _fmt(bb["redistribution"]["value"][j], 4),
                         _fmt(bb["dissipation"]["value"][j], 4)])
    inner = Page("budget")
    inner.table(["law", "particle", "measured", "lossless", "fitted", "redistribution", "dissipation"], rows,
                numeric=(1, 2, 3, 4, 5, 6))
    page.details("budget table", inner)
    page.section("restitution", "Restitution of the fitted laws")
    page.figure(_restitution_figure(doc["laws"]), "e(v) of each fitted law with its 95 % band")
    page.section("residuals", "Residuals")
    page.figure(_residual_figure(pb, res), f"normalized residuals of the {best} fit")
    return page.render()


def report_section(page, doc):
    """The section ``ldvkit report --fit LAW`` adds to the report page: the fitted parameters, the energy budget
    as a stacked figure and its table."""
    best = doc["best_law"]
    page.section("fit", f"Dissipation fit ({best})")
    page.p(f"ldvkit fit on this folder: each shot at its own v0 against the simulation over the leading-pulse "
           f"windows ({doc['data']['n_traces']} traces, {doc['data']['n_points']} samples, weights "
           f"{doc['data']['weights']}). Full results in fit.json.")
    for w in doc["warnings"]:
        page.note(w)
    rows = [[name, k, _fmt(v["value"]), _fmt(v["stderr"], 3), f"[{_fmt(v['ci95'][0])}, {_fmt(v['ci95'][1])}]",
             v["unit"], _fmt(e["chi2_reduced"]), _fmt(e["aic"], 8)]
            for name, e in doc["laws"].items() for k, v in e["parameters"].items()]
    page.table(["law", "parameter", "value", "stderr", "95 % interval", "unit", "chi2 reduced", "AIC"], rows,
               numeric=(2, 3, 6, 7))
    page.figure(_stack_figure(doc["energy_budget_by_law"]), "energy budget of the leading pulse: what stays, what "
                "is dissipated (lossless - fitted), what is redistributed (1 - lossless)", name="fit_budget")
    b = doc["energy_budget"]
    page.table(["particle", "measured", "lossless", "fitted", "redistribution", "dissipation"],
               [[p, _fmt(b["measured"]["mean"][j], 4), _fmt(b["lossless"]["value"][j], 4),
                 _fmt(b["fitted"]["value"][j], 4), _fmt(b["redistribution"]["value"][j], 4),
                 _fmt(b["dissipation"]["value"][j], 4)] for j, p in enumerate(b["particles"])],
               numeric=(0, 1, 2, 3, 4, 5), caption=f"budget ({best}) at v0 = {b['v0_m_s']:g} m/s")
