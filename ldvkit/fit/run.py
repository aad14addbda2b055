"""``fit_folders``: data -> one fit per law -> energy budget -> fit.json, fit.h5, fit.html in OUT (atomically)."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import math
import time
from pathlib import Path

import numpy as np

from .._files import json_safe, staged_output, write_json
from .._version import __version__
from . import budget as _budget
from . import data as _data
from . import engine as _engine
from . import laws as _laws
from . import model as _model
from . import page as _page

__all__ = ["fit_folders", "compute", "check_out", "FIT_FILES"]

FIT_FILES = ("fit.json", "fit.html", "fit.h5")
#: Impact speeds (m/s) at which the page and fit.json give the fitted law's restitution e(v).
E_OF_V = (0.1, 0.2, 0.47, 0.94, 1.88, 3.0)


def check_out(folders, out) -> Path:
    """OUT must not be (inside) a FOLDER nor contain one, and may only replace an earlier fit (fit.json)."""
    out_r = Path(out).resolve()
    for f in folders:
        fr = Path(f).resolve()
        if out_r == fr or fr in out_r.parents:
            raise ValueError(f"output folder {out} is inside the shot folder {f}; choose an OUT outside it")
        if out_r in fr.parents:
            raise ValueError(f"output folder {out} contains the shot folder {f}; choose another OUT")
    if out_r.exists():
        if not out_r.is_dir():
            raise ValueError(f"output {out} exists and is not a directory")
        if any(out_r.iterdir()) and not (out_r / "fit.json").is_file():
            raise ValueError(f"output folder {out} exists, is not empty and holds no ldvkit fit (no fit.json); "
                             f"refusing to replace it")
    return out_r


def _law_entry(problem, res, boot=None):
    params, parts = {}, {}
    names = problem.names
    for j, p in enumerate(problem.params):
        v = float(res["values"][j])
        se_d = float(res["stderr_diameter"][j]) if "stderr_diameter" in res else 0.0
        se_s = float(res.get("stderr_statistical", res["stderr"])[j])     # shot-robust (or classical)
        samples = None
        if boot is not None:                # the replicates' spread is then the statistical part
            samples = boot[:, j] * p.typical
            se_s = float(np.std(samples, ddof=1))
        se = math.hypot(se_s, se_d)
        params[p.name] = {"value": v, "stderr": se, "ci95": _engine.ci95_from(v, se, samples, se_d), "unit": p.unit}
        parts[p.name] = {"statistical": se_s, "diameter": se_d}
    corr = np.asarray(res["correlation"], dtype=float)
    return {"law": problem.law, "parameters": params, "stderr_parts": parts,
            "correlation": {"names": names, "matrix": [[_num(c) for c in row] for row in corr]},
            "chi2_reduced": float(res["chi2_reduced"]), "n_points": int(res["n_points"]), "aic": float(res["aic"]),
            "converged": bool(res["converged"]), "message": res["message"],
            "stderr_scaled_by_chi2": res["cov_scaled"],
            "stderr_method": "bootstrap" if boot is not None else res["stderr_method"],
            "n_evaluations": int(res["nfev"]),
            "warnings": list(res["warnings"])}


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _budget_entry(problem, fd, fi, res, boot):
    """The energy budget of folder ``fd`` (``problem.folders[fi]``) for one fitted law (:mod:`ldvkit.fit.budget`)."""
    st = problem.state(res["x"])
    # particles whose leading-pulse window is centred (not clipped at bead 1)
    half = _budget.window_half(fd.smap)
    particles = [int(p) for p in fd.smap.particles if p > half]
    loss, fitted, fitted_res = _budget.model_energies(problem, fi, st, particles)
    keep = [j for j, p in enumerate(particles) if np.isfinite(loss[j]) and np.isfinite(fitted[j])]
    particles = [particles[j] for j in keep]
    loss, fitted = loss[keep], fitted[keep]
    # uncertainty of the fitted energy: bootstrap replicates, else the delta method over the parameters
    if boot is not None:
        reps = []
        for xb in boot:
            _l, fb, _r = _budget.model_energies(problem, fi, problem.state(xb), particles)
            reps.append(fb)
        reps = np.array(reps)
        f_lo, f_hi = np.nanpercentile(reps, 2.5, axis=0), np.nanpercentile(reps, 97.5, axis=0)
        d_reps = loss[None] - reps
        d_lo, d_hi = np.nanpercentile(d_reps, 2.5, axis=0), np.nanpercentile(d_reps, 97.5, axis=0)
    else:
        grads = []
        idx = [j for j, p in enumerate(problem.params) if p.kind in ("law", "drag")]
        for j in idx:
            xj = np.array(res["x"], dtype=float)
            h = problem.params[j].step
            lo, hi = problem.bounds()
            if xj[j] + h > hi[j]:
                h = -h
            xj[j] += h
            _l, fj, _r = _budget.model_energies(problem, fi, problem.state(xj), particles)
            grads.append((fj - fitted) / (h * problem.params[j].typical))
        if idx:
            G = np.array(grads)                    # (k, n)
            C = res["cov"][np.ix_(idx, idx)]
            se = np.sqrt(np.clip(np.einsum("kn,kl,ln->n", G, C, G), 0, None))
        else:
            se = np.zeros_like(fitted)
        f_lo, f_hi = fitted - 1.96 * se, fitted + 1.96 * se
        d_lo, d_hi = (loss - fitted) - 1.96 * se, (loss - fitted) + 1.96 * se
    meas, why = _budget.measured_energies(fd, particles)
    if meas is None:
        m_mean = m_std = [None] * len(particles)
        m_n = [0] * len(particles)
        m_ci = [[None] * len(particles), [None] * len(particles)]
    else:
        n = np.sum(np.isfinite(meas), axis=0)
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.where(n > 0, np.nansum(meas, axis=0) / np.maximum(n, 1), np.nan)
            std = np.array([np.nanstd(meas[:, j], ddof=1) if n[j] > 1 else np.nan for j in range(len(particles))])
            half = 1.96 * std / np.sqrt(np.maximum(n, 1))
        m_mean, m_std, m_n = [_num(x) for x in mean], [_num(x) for x in std], [int(x) for x in n]
        m_ci = [[_num(x) for x in mean - half], [_num(x) for x in mean + half]]

    def entry(v, lo, hi):
        return {"value": [_num(x) for x in v], "ci95": [[_num(x) for x in lo], [_num(x) for x in hi]]}

    out = {"folder": fd.label, "v0_m_s": fd.v0_nominal, "particles": particles,
           "measured": {"mean": m_mean, "std": m_std, "n": m_n, "ci95": m_ci},
           "lossless": entry(loss, loss, loss), "fitted": entry(fitted, f_lo, f_hi),
           "redistribution": entry(1 - loss, 1 - loss, 1 - loss),
           "dissipation": entry(loss - fitted, d_lo, d_hi)}
    if why:
        out["measured_note"] = f"measured leading-pulse energy not computed: {why}"
    return out, fitted_res


def _restitution(problem, res, boot, fd):
    """e(v) of the fitted law for two heavy beads, with a 95 % band (bootstrap or +-1.96 stderr on each coefficient
    moved together along the covariance's first direction)."""
    if problem.law is None:
        return None
    chainspec = fd.experiment.chain
    radius = float(np.max(chainspec.diameters_mm)) * 0.5e-3
    mat = fd.chain.material
    st = problem.state(res["x"])
    e = _laws.restitution(problem.law, st["coeffs"], E_OF_V, radius_m=radius, material=mat)
    idx = [j for j, p in enumerate(problem.params) if p.kind == "law"]
    if boot is not None:
        es = np.array([_laws.restitution(problem.law, problem.state(xb)["coeffs"], E_OF_V, radius_m=radius,
                                         material=mat) for xb in boot[: min(len(boot), 40)]])
        lo, hi = np.percentile(es, 2.5, axis=0), np.percentile(es, 97.5, axis=0)
    else:
        band = []
        for sgn in (-1.96, 1.96):
            x = np.array(res["x"], dtype=float)
            for j in idx:
                x[j] += sgn * res["stderr"][j] / problem.params[j].typical
            lo_b, hi_b = problem.bounds()
            x = np.clip(x, lo_b, hi_b)
            band.append(_laws.restitution(problem.law, problem.state(x)["coeffs"], E_OF_V, radius_m=radius,
                                          material=mat))
        lo, hi = np.minimum(*band), np.maximum(*band)
    return {"v_m_s": list(E_OF_V), "e": [float(x) for x in e], "ci95": [[float(x) for x in lo], [float(x) for x in hi]],
            "pair": f"two beads of {2e3 * radius:g} mm"}


def compute(folders, *, law="dashpot", drag=False, free=(), bootstrap=0, jobs=1, scheduler=None,
                budget_folders=(), diameter_tol_mm=0.0025, v0_grid_rel=_model.V0_GRID_REL, seed=0, progress=False, log=None):
    """Fit dissipative contact laws to shot folders (nothing written; :func:`fit_folders` writes OUT).

    Parameters
    ----------
    folders : sequence of path
        Shot folders (any chains, any striker velocities).
    law : str or sequence of str
        One of :data:`ldvkit.fit.laws.LAW_NAMES`, ``"all"`` (every law the simulator integrates), or a list of laws.
    drag : bool
        Also fit on-site drag.
    free : sequence of str
        Extra free parameters (:data:`ldvkit.fit.model.FREE_NAMES`).
    budget_folders : sequence of path
        Folders not fitted whose energy budget is computed with each fitted law (calibrate on a monomer chain,
        split redistribution from dissipation on a resonant one); the first is ``energy_budget``'s folder
        (default: the first FOLDER).
    bootstrap : int
        Bootstrap replicates (0: uncertainties from the Jacobian).
    jobs : int
        Worker processes (1: serial).
    scheduler : str, optional
        Dask scheduler address or ``"local"``.
    diameter_tol_mm : float, mm
        Prior width of the light-bead diameter.
    v0_grid_rel : float
        Shared-v0 grid step (:data:`ldvkit.fit.model.V0_GRID_REL`).
    seed : int
        Bootstrap seed.
    log : callable, optional
        Called with one line of progress per stage.

    Returns
    -------
    doc : dict
        The content of fit.json.
    data : FitData
    problems, results : dict
        Per law, the :class:`~ldvkit.fit.model.Problem` and the :func:`~ldvkit.fit.engine.fit_problem` result.
    fitted_sims : dict
        Per law, the fitted simulation (sim.Result) of the first folder at its nominal v0.

    Raises
    ------
    ldvkit.fit.model.DegenerateError
        v0, scale and E all free.
    ValueError
        Unsafe OUT, bad options, or nothing usable in the folders.
    """
    say = log or (lambda s: None)
    folders = [str(f) for f in folders]
    if not folders:
        raise ValueError("ldvkit fit needs at least one FOLDER")
    laws = list(_laws.available_laws()) if law == "all" else [law] if isinstance(law, str) else list(law)
    for name in laws:
        _laws.law_params(name)                     # validate before reading anything
    free = _model.check_free(free)
    if int(bootstrap) < 0:
        raise ValueError(f"--bootstrap {bootstrap}: need >= 0")
    budget_folders = [str(f) for f in budget_folders]
    t_start = time.perf_counter()
    timings = {}
    with _engine.Executor(jobs, scheduler) as ex:
        t0 = time.perf_counter()
        data = _data.load(folders, jobs=max(1, int(jobs)) if scheduler is None else 1, progress=progress)
        timings["data_s"] = time.perf_counter() - t0
        say(f"data: {len(data.index)} traces, {data.n_points} samples from {len(folders)} folder(s)")
        # validate the free set (the degeneracy) on the first law's problem before fitting anything
        problems = {name: _model.build_problem(data, name, drag=drag, free=free, diameter_tol_mm=diameter_tol_mm,
                                               v0_grid_rel=v0_grid_rel) for name in laws}
        results, entries, boots = {}, {}, {}
        first = None
        for name in laws:
            t0 = time.perf_counter()
            pb = problems[name]
            x0 = None if first is None else _matched_start(pb, *first, data.folders[0])
            res = _engine.fit_problem(pb, ex, x0=x0)
            if first is None:
                first = (problems[name], res)
            if diameter_tol_mm > 0:   # the beads' own diameters within the tolerance: a systematic error, added
                res = _engine.with_diameter(res, pb, _engine.diameter_covariance(pb, res["x"], res["J"],
                                                                                 diameter_tol_mm, ex))
            boot = None
            if bootstrap:
                boot, n_conv = _engine.bootstrap(pb, res["x"], int(bootstrap), ex, J=res["J"], seed=seed)
                if n_conv < len(boot):
                    res["warnings"].append(f"{len(boot) - n_conv} of {len(boot)} bootstrap replicates took "
                                           f"{_engine.BOOTSTRAP_STEPS} Gauss-Newton steps without settling "
                                           f"below 1e-6 (kept)")
            results[name], boots[name] = res, boot
            entries[name] = _law_entry(pb, res, boot)
            if bootstrap:
                entries[name]["bootstrap"] = {"replicates": int(bootstrap), "converged": n_conv, "seed": seed,
                                              "resampling": "repetitions within each particle of each v0 group",
                                              "refit": "Gauss-Newton steps from the optimum, the full fit's "
                                                       "Jacobian held fixed, residuals simulated at each step"}
            timings[f"fit_{name}_s"] = time.perf_counter() - t0
            vals = ", ".join(f"{k}={v['value']:.5g}+-{v['stderr']:.2g}" for k, v in entries[name]["parameters"].items()
                             if not k.startswith("t_offset"))
            say(f"{name}: {vals}; chi2_red={res['chi2_reduced']:.4g}, AIC={res['aic']:.6g} "
                f"({res['nfev']} evaluations, {timings[f'fit_{name}_s']:.1f} s)")
        best = min(laws, key=lambda n: results[n]["aic"])
        t0 = time.perf_counter()
        # the budget of every fitted folder and of every --budget folder (simulated with the fitted law, not fitted)
        extra = _data.load(budget_folders, progress=progress).folders if budget_folders else []
        taken = {fd.label for fd in data.folders}
        for fd in extra:
            while fd.label in taken:
                fd.label += "-budget"
            taken.add(fd.label)
        targets = list(data.folders) + list(extra)
        budgets_all = {fd.label: {} for fd in targets}
        fitted_sims, restit = {}, {}
        for name in laws:
            pb = problems[name]
            pbx = dataclasses.replace(pb, folders=pb.folders + [_model.folder_entry(fd) for fd in extra])
            for fi, fd in enumerate(targets):
                b, res_sim = _budget_entry(pbx, fd, fi, results[name], boots[name])
                budgets_all[fd.label][name] = b
                if fi == 0:
                    fitted_sims[name] = res_sim
            restit[name] = _restitution(pb, results[name], boots[name], data.folders[0])
            entries[name]["restitution"] = restit[name]
        primary = (extra[0] if extra else data.folders[0]).label
        timings["budget_s"] = time.perf_counter() - t0
    # how much the split depends on the law (issue 18: up to ~30 % in the literature on R1): at the last particle
    # every law's budget has
    by_law = budgets_all[primary]
    common = sorted(set.intersection(*(set(b["particles"]) for b in by_law.values())))
    dependence = None
    if common:
        pl = common[-1]
        d = {n: b["dissipation"]["value"][b["particles"].index(pl)] for n, b in by_law.items()}
        vals = [v for v in d.values() if v is not None]
        mean = float(np.mean(vals)) if vals else float("nan")
        dependence = {"folder": primary, "particle": pl, "dissipation": d,
                      "relative_spread": _num((max(vals) - min(vals)) / mean) if len(vals) > 1 and mean > 0 else None}
    warnings_all = [w for n in laws for w in entries[n]["warnings"]]
    notes = [n for fd in data.folders for n in fd.notes]
    doc = {
        "ldvkit_fit": 1, "ldvkit_version": __version__,
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "folders": [{"label": fd.label, "path": str(Path(fd.path).resolve()), "n_traces": len(fd.traces),
                     "v0_groups": fd.groups, "v0_nominal_m_s": fd.v0_nominal} for fd in data.folders],
        "budget_folders": [str(Path(f).resolve()) for f in budget_folders],
        "options": {"law": law if isinstance(law, str) else list(law), "drag": bool(drag), "free": list(free), "bootstrap": int(bootstrap), "jobs": int(jobs),
                    "scheduler": scheduler, "diameter_tol_mm": diameter_tol_mm, "v0_grid_rel": v0_grid_rel,
                    "seed": seed},
        "data": {"n_traces": len(data.index), "n_points": data.n_points,
                 "window": f"from {_data.WINDOW_BEFORE_S * 1e6:g} us before each particle's arrival (v > "
                           f"{_data.ARRIVAL_FRACTION:g} v0 in the lossless model) to {_data.WINDOW_AFTER_S * 1e6:g} us "
                           "after it, closed before the wall echo",
                 "weights": "1 / sigma of each trace's pre-impact samples (t < 0)",
                 "stderr": "shot-robust (cluster-robust sandwich, each trace a cluster; never below the classical "
                           "(J^T J)^-1 one) without --bootstrap; with it, the replicates' spread",
                 "v0": "each shot at its own v0 (manifest striker_velocity_m_s); shots within "
                       f"{100 * v0_grid_rel:g} % share one simulation, Hertz-rescaled to each shot"},
        "laws": entries, "best_law": best,
        "energy_budget": budgets_all[primary][best], "energy_budget_by_law": budgets_all[primary],
        "energy_budgets": budgets_all, "budget_law_dependence": dependence,
        "warnings": warnings_all, "notes": notes,
    }
    timings["total_s"] = time.perf_counter() - t_start
    doc["timings_s"] = {k: round(v, 3) for k, v in timings.items()}
    return json_safe(doc), data, problems, results, fitted_sims


def _matched_start(pb, pb_first, res_first, fd):
    """Starting point of a law after a first one was fitted: the same restitution of two heavy beads at the
    nominal v0 (the small-loss ``1 - e`` is proportional to each law's coefficient; /work/shared/physics/
    dissipation.md pins the laws this way), the other parameters (time offsets, free ones) as fitted."""
    x = pb.x0()
    st = pb_first.state(res_first["x"])
    radius = float(np.max(fd.experiment.chain.diameters_mm)) * 0.5e-3
    v = [fd.v0_nominal]
    loss1 = 1.0 - float(_laws.restitution(pb_first.law, st["coeffs"], v, radius_m=radius, material=fd.chain.material)[0])
    coeffs0 = {p.name: p.start for p in pb.params if p.kind == "law"}
    loss0 = 1.0 - float(_laws.restitution(pb.law, coeffs0, v, radius_m=radius, material=fd.chain.material)[0])
    ratio = loss1 / loss0 if loss0 > 0 and loss1 > 0 else 1.0
    lo, hi = pb.bounds()
    named = dict(zip(pb_first.names, res_first["x"]))
    for j, p in enumerate(pb.params):
        if p.kind == "law" and p.name != "p":
            zero = 1.0 if p.name == "eps" else 0.0          # the lossless value
            val = zero + (p.start - zero) * ratio
            x[j] = val / p.typical
        elif p.kind != "law" and p.name in named:
            x[j] = named[p.name]
    return np.clip(x, lo, hi)


def fit_folders(folders, out, **options):
    """Fit dissipative contact laws to shot folders and write OUT/fit.json, fit.html, fit.h5 (atomically).

    ``options`` are those of :func:`compute`; OUT must not be (inside) a FOLDER nor contain one, and may only
    replace an earlier fit.

    Returns
    -------
    dict
        The content of fit.json.
    """
    folders = [str(f) for f in folders]
    _model.check_free(options.get("free", ()))          # a bad command line is refused before anything else
    law = options.get("law", "dashpot")
    for name in (_laws.available_laws() if law == "all" else [law] if isinstance(law, str) else law):
        _laws.law_params(name)
    out_r = check_out(folders + [str(f) for f in options.get("budget_folders", ())], out)
    doc, data, problems, results, fitted_sims = compute(folders, **options)
    with staged_output(out_r) as staged:
        write_json(doc, staged / "fit.json")
        _write_h5(staged / "fit.h5", fitted_sims, doc)
        html = _page.render(doc, data, problems, results, fitted_sims)
        (staged / "fit.html").write_text(html, encoding="utf-8")
    return doc


def _write_h5(path, sims, doc):
    """fit.h5: per law ``/<law>`` the fitted simulation of the first folder at its nominal v0 (sim's layout:
    ``t``, ``u``, ``v`` (n_beads, n_t), ``striker/u``, ``striker/v``, ``chain/radii``, ``chain/masses``), the
    fitted parameters as attributes; root attribute ``best_law``."""
    import h5py  # lazy: h5py only when fit.h5 is written (the fit's pool workers import ldvkit.fit)
    with h5py.File(path, "w") as h:
        h.attrs["ldvkit_version"] = __version__
        h.attrs["best_law"] = doc["best_law"]
        h.attrs["folder"] = doc["folders"][0]["label"]
        for name, res in sims.items():
            g = h.create_group(name)
            g.create_dataset("t", data=res.t)
            g.create_dataset("u", data=res.u, compression="gzip")
            g.create_dataset("v", data=res.v, compression="gzip")
            g.create_dataset("striker/u", data=res.striker_u)
            g.create_dataset("striker/v", data=res.striker_v)
            g.create_dataset("chain/radii", data=res.chain.radii)
            g.create_dataset("chain/masses", data=res.chain.masses)
            g.attrs["v0_m_s"] = float(res.v0)
            g.attrs["dt"] = float(res.dt)
            g.attrs["sample_rate"] = float(res.sample_rate)
            for k, v in doc["laws"][name]["parameters"].items():
                g.attrs[k] = v["value"]
