"""The optimiser: ``scipy.optimize.least_squares`` on the simulator, its Jacobian and bootstrap as executor tasks.

One evaluation is a list of simulations (:meth:`~ldvkit.fit.model.Problem.sim_jobs`); a forward-difference
Jacobian is one evaluation per free parameter, all submitted at once; a bootstrap replicate (repetitions
resampled with replacement within each particle of each v0 group) is a whole refit, one task each. Tasks run on
the sweep's executors (:mod:`ldvkit.sweep.runner`): in this process (``jobs=1``), a local process pool, or Dask.
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.optimize

from .._pool import process_pool
from ..sweep import runner
from . import model as _model

__all__ = ["Executor", "fit_problem", "evaluate", "bootstrap", "resample_counts", "shot_robust_covariance",
           "diameter_covariance", "diameter_sensitivity", "with_diameter",
           "CORRELATION_WARN", "BOOTSTRAP_STEPS", "MIN_CLUSTERS"]

#: Correlations above this (in absolute value) are reported as warnings.
CORRELATION_WARN = 0.95


class Executor:
    """Where tasks run: serial (``jobs=1``), a local process pool (``jobs > 1``) or a Dask scheduler.

    Parameters
    ----------
    jobs : int
    scheduler : str, optional
        A Dask scheduler address or ``"local"`` (:func:`ldvkit.sweep.runner.dask_executor`).
    """
    def __init__(self, jobs=1, scheduler=None):
        self.jobs = max(1, int(jobs))
        self._pool = None
        self._cm = None
        if scheduler:
            # the sweep's Dask executor (a context: a local cluster lives as long as this Executor)
            self._cm = runner.dask_executor(scheduler)
            self._pool = self._cm.__enter__()
            try:
                self.workers = max(1, len(self._pool._client.scheduler_info()["workers"]))
            except Exception:                     # noqa: BLE001 - only the chunking depends on it
                self.workers = max(self.jobs, 2)
        elif self.jobs > 1:
            runner.warm_worker()
            self._pool = process_pool(self.jobs)      # (its workers end with this process, as the sweep's)
            self.workers = self.jobs
        else:
            self.workers = 1

    @property
    def parallel(self) -> bool:
        return self._pool is not None

    def map(self, fn, items):
        items = list(items)
        if self._pool is None or len(items) <= 1:
            return [fn(i) for i in items]
        return list(self._pool.map(fn, items))

    def close(self):
        if self._cm is not None:
            self._cm.__exit__(None, None, None)
            self._cm = None
        elif self._pool is not None:
            self._pool.shutdown()
        self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _chunks(jobs, n):
    """Split ``jobs`` into ``n`` chunks of about equal simulated time (longest first, greedy)."""
    n = max(1, min(n, len(jobs)))
    cost = [j[3] for j in jobs]
    order = np.argsort(cost)[::-1]
    bins = [[] for _ in range(n)]
    load = np.zeros(n)
    for i in order:
        k = int(np.argmin(load))
        bins[k].append(int(i))
        load[k] += cost[i]
    return [b for b in bins if b]


def _run(jobs, executor):
    """Each simulation job's output (:func:`~ldvkit.fit.model.run_job`), in chunks on the executor."""
    if executor is not None and executor.parallel:
        groups = _chunks(jobs, 2 * executor.workers)
        outs = executor.map(_model.run_jobs, [[jobs[i] for i in g] for g in groups])
        result = [None] * len(jobs)
        for g, out in zip(groups, outs):
            for i, o in zip(g, out):
                result[i] = o
        return result
    return [_model.run_job(j) for j in jobs]


def evaluate(problem, xs, executor=None, *, law=None, lossless=False):
    """The model prediction (m/s, at every data sample) at each parameter vector of ``xs``."""
    per = [problem.sim_jobs(x, law, lossless=lossless) for x in xs]
    flat = [(k, i) for k, jobs in enumerate(per) for i in range(len(jobs))]
    jobs = [per[k][i][1] for k, i in flat]
    result = _run(jobs, executor)
    preds = []
    for k, x in enumerate(xs):
        idx = [n for n, (kk, _i) in enumerate(flat) if kk == k]
        preds.append(problem.assemble(x, [per[k][flat[n][1]][0] for n in idx], [result[n] for n in idx]))
    return preds


class _Objective:
    """Residuals and forward-difference Jacobian of a problem; the last evaluation is cached."""
    def __init__(self, problem, executor):
        self.p, self.ex = problem, executor
        self.steps = np.array([q.step for q in problem.params])
        self.lo, self.hi = problem.bounds()
        self._x = self._r = None
        self.J = self.Jx = None
        self.nfev = 0

    def fun(self, x):
        if self._x is not None and np.array_equal(x, self._x):
            return self._r
        pred = evaluate(self.p, [x], self.ex)[0]
        self.nfev += 1
        r = self.p.residuals(x, pred)
        bad = ~np.isfinite(r)
        if bad.any():
            r = np.where(bad, 1e3, r)        # a simulation shorter than a window: a large, finite penalty
        self._x, self._r = np.array(x, dtype=float), r
        return r

    def jac(self, x):
        r0 = self.fun(x)
        xs, hs = [], []
        for j in range(x.size):
            h = self.steps[j]
            if x[j] + h > self.hi[j]:
                h = -h
            xj = np.array(x, dtype=float)
            xj[j] += h
            xs.append(xj)
            hs.append(h)
        preds = evaluate(self.p, xs, self.ex)
        self.nfev += len(xs)
        J = np.empty((r0.size, x.size))
        for j, (xj, pj, h) in enumerate(zip(xs, preds, hs)):
            rj = self.p.residuals(xj, pj)
            rj = np.where(np.isfinite(rj), rj, 1e3)
            J[:, j] = (rj - r0) / h
        self.J, self.Jx = J, np.array(x, dtype=float)
        return J


def fit_problem(problem, executor=None, *, x0=None, max_nfev=None):
    """Least-squares fit of ``problem``.

    Returns
    -------
    dict
        ``x`` (internal), ``values``, ``cov`` (physical units: the shot-robust covariance,
        :func:`shot_robust_covariance`, each variance at least the classical one, ``(J^T J)^-1`` scaled by
        chi2_reduced when that exceeds 1; the classical one alone with fewer than :data:`MIN_CLUSTERS` traces),
        ``stderr_method`` ("shot-robust" or "classical"), ``n_clusters``,
        ``stderr``, ``correlation``, ``chi2``, ``chi2_reduced``, ``n_points``, ``aic`` (chi2 + 2 k),
        ``converged``, ``message``, ``nfev``, ``warnings``, ``residuals`` (data part), ``J`` (the residuals' Jacobian,
        internal units), ``cov_scaled``.
    """
    obj = _Objective(problem, executor)
    lo, hi = problem.bounds()
    x0 = problem.x0() if x0 is None else np.clip(np.asarray(x0, dtype=float), lo, hi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sol = scipy.optimize.least_squares(obj.fun, x0, jac=obj.jac, bounds=(lo, hi), method="trf", x_scale=1.0,
                                           ftol=1e-7, xtol=1e-7, gtol=1e-8,
                                           max_nfev=max_nfev or 30 * (x0.size + 1))
    x = sol.x
    r = obj.fun(x)
    J = obj.J if obj.J is not None and np.array_equal(obj.Jx, x) else obj.jac(x)
    n_pts = problem.t.size if problem.counts is None else int(problem.counts[problem.trace].sum())
    k = x.size
    chi2 = float(np.sum(r ** 2))
    dof = max(n_pts - k, 1)
    chi2_red = chi2 / dof
    typ = np.array([q.typical for q in problem.params])
    try:
        cov_i = np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:
        cov_i = np.full((k, k), np.nan)
    scaled = chi2_red > 1
    cov_classical = cov_i * (chi2_red if scaled else 1.0)
    cov_robust, n_clusters = shot_robust_covariance(cov_i, J, r, problem.trace, problem.t.size)
    robust = n_clusters >= MIN_CLUSTERS and bool(np.all(np.isfinite(cov_robust)))
    cov = _floored(cov_robust, cov_classical) if robust else cov_classical
    cov = cov * np.outer(typ, typ)
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    notes = []
    names = problem.names
    for a in range(k):
        for b in range(a + 1, k):
            if abs(corr[a, b]) > CORRELATION_WARN:
                notes.append(f"correlation of {names[a]} and {names[b]} is {corr[a, b]:+.3f} (above "
                             f"{CORRELATION_WARN}): the data hardly separate them")
    converged = bool(sol.status > 0)
    return {"x": x, "values": problem.values(x), "cov": cov, "stderr": se, "correlation": corr, "chi2": chi2,
            "chi2_reduced": chi2_red, "n_points": int(n_pts), "aic": chi2 + 2 * k, "converged": converged,
            "message": str(sol.message), "nfev": obj.nfev, "warnings": notes, "cov_scaled": bool(scaled),
            "stderr_method": "shot-robust" if robust else "classical", "n_clusters": int(n_clusters),
            "residuals": r[:problem.t.size], "J": J}


#: Fewest traces (shots) for the shot-robust covariance; below it the classical one is reported.
MIN_CLUSTERS = 10


def shot_robust_covariance(cov_i, J, r, trace, n_data):
    """Covariance of the fitted parameters that holds when each shot's residuals are correlated (internal units).

    The residuals of one trace are not independent on measured (and synthetic) shots: the shot's own impact-time
    error (the time offset is fitted per v0 group, not per shot), its v0 error and any per-shot gain move the whole
    trace together, so ``(J^T J)^-1``, even scaled by chi2_reduced, is optimistic (it counts every sample as
    independent information). This is the cluster-robust ("sandwich") estimator with each trace a cluster
    (Liang & Zeger 1986; the CR1 small-sample factor ``G/(G-1) (N-1)/(N-k)``)::

        cov = B M B,  B = (J^T J)^-1,  M = sum_g s_g s_g^T,  s_g = sum_{i in trace g} J_i r_i

    Shots are independent impacts, so traces are; a prior term is a cluster of its own. On white noise it equals
    the classical estimate to within its own scatter (~ 1/sqrt(G)).

    Parameters
    ----------
    cov_i : ndarray (k, k)
        ``(J^T J)^-1``.
    J, r : ndarray (n, k), (n,)
        Jacobian and residuals (the ``n_data`` data rows first, then the priors).
    trace : ndarray of int (n_data,)
        Trace index of each data row.

    Returns
    -------
    cov : ndarray (k, k)
    n_clusters : int
        Traces with data (the number of independent shots behind the estimate).
    """
    n, k = J.shape
    g = J[:n_data] * r[:n_data, None]
    n_tr = int(trace.max()) + 1 if trace.size else 0
    s = np.stack([np.bincount(trace, weights=g[:, j], minlength=n_tr) for j in range(k)], axis=1) if n_tr \
        else np.zeros((0, k))
    s = s[np.bincount(trace, minlength=n_tr) > 0]
    n_clusters = s.shape[0]
    s = np.vstack([s, J[n_data:] * r[n_data:, None]])
    n_g = s.shape[0]
    if n_g < 2 or n <= k:
        return np.full((k, k), np.nan), n_clusters
    meat = s.T @ s * (n_g / (n_g - 1)) * ((n - 1) / (n - k))
    return cov_i @ meat @ cov_i, n_clusters


def diameter_covariance(problem, x, J, tol_mm, executor=None):
    """Covariance of the fitted parameters (internal units) from the beads' unknown diameters.

    Each bead of a real chain has its own diameter within the grade tolerance (uniform in +- ``tol_mm``, the same
    in every shot), while the fit simulates experiment.toml's nominal ones. That error is the same in every shot,
    so neither the shot-robust covariance nor the bootstrap (which resamples shots) sees it, and it biases the
    coefficients: on synth folders with a 2.5 um scatter the intervals without it held the truth in 85 % of the
    folders (docs/DESIGN.md). Linear propagation::

        cov = B (J^T S) Sigma (J^T S)^T B,  B = (J^T J)^-1,  Sigma = tol^2 / 3 (each bead, independent)

    ``S`` holds, per bead, the weighted change of every prediction with that bead's diameter (one evaluation of the
    folder's simulations per bead, the bead's diameter moved by ``tol_mm``; the beads of every folder, the striker
    not). The fitted light diameter (``--free light_diameter``) is each light bead's starting point.

    Returns
    -------
    ndarray (k, k)
    """
    A = diameter_sensitivity(problem, x, J, tol_mm, executor)
    return A @ A.T * (tol_mm ** 2 / 3.0)


def diameter_sensitivity(problem, x, J, step_mm, executor=None):
    """Shift of the fitted parameters (internal units) per mm that a bead's real diameter exceeds experiment.toml's,
    to first order: ``-B J^T S``, columns the beads of every folder in order (:func:`diameter_covariance`; each
    bead's diameter moved by ``step_mm``; ``J`` the residuals' Jacobian, ``r = w (d - pred)``).

    Returns
    -------
    ndarray (k, n_beads in all)
    """
    x = np.asarray(x, dtype=float)
    st = problem.state(x)
    offsets = np.concatenate([[0], np.cumsum(np.bincount(problem.trace, minlength=problem.tr_folder.size))])
    base = problem.sim_jobs(x)
    tasks = []                          # (rows served, job) per (folder, bead)
    for fi in range(len(problem.folders)):
        n_beads = len(problem.folders[fi]["chainspec"].diameters_mm)
        mine = [(served, job) for served, job in base if problem.tr_folder[served[0]] == fi]
        for b in range(n_beads):
            chain = problem.chain(fi, st, bead_delta_mm=(b, step_mm))
            tasks.append([(served, (chain,) + job[1:]) for served, job in mine])
    flat = [job for jobs in tasks for _served, job in jobs]
    if not flat:
        return np.zeros((x.size, 0))
    out = iter(_run(flat + [job for _s, job in base], executor))
    outs = [[next(out) for _ in jobs] for jobs in tasks]
    pred0 = problem.assemble(x, [sv for sv, _j in base], [next(out) for _ in base])
    cols = []
    for jobs, res in zip(tasks, outs):
        pred = pred0.copy()
        pred_b = problem.assemble(x, [sv for sv, _j in jobs], res)
        rows = np.concatenate([np.arange(offsets[j], offsets[j + 1]) for sv, _j in jobs for j in sv])
        pred[rows] = pred_b[rows]
        col = problem.w * (pred - pred0) / step_mm           # d(-residual)/d(diameter), per mm
        cols.append(np.where(np.isfinite(col), col, 0.0))     # (a window past a simulation's end: penalised, flat)
    S = np.array(cols).T                                      # (n_data, n_beads in all)
    # the data's d = pred(x, D + dD) ~ pred + (S / w) dD, refitted at D: J dx = -S dD in the least-squares sense
    return -np.linalg.pinv(J.T @ J) @ (J[:S.shape[0]].T @ S)


def with_diameter(res, problem, cov_d):
    """``res`` (:func:`fit_problem`) with the diameter covariance ``cov_d`` (internal units,
    :func:`diameter_covariance`) added: ``cov``, ``stderr`` and ``correlation`` are then the totals,
    ``stderr_statistical`` and ``stderr_diameter`` the two parts (physical units)."""
    typ = np.array([q.typical for q in problem.params])
    add = cov_d * np.outer(typ, typ)
    out = dict(res)
    out["cov"] = res["cov"] + add
    out["stderr_statistical"] = res["stderr"]
    out["stderr_diameter"] = np.sqrt(np.clip(np.diag(add), 0, None))
    out["stderr"] = np.sqrt(np.clip(np.diag(out["cov"]), 0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        out["correlation"] = out["cov"] / np.outer(out["stderr"], out["stderr"])
    return out


def _floored(cov, floor):
    """``cov`` with each variance raised to at least ``floor``'s (its correlations kept)."""
    d = np.sqrt(np.clip(np.diag(cov), 0, None))
    want = np.sqrt(np.maximum(d ** 2, np.clip(np.diag(floor), 0, None)))
    with np.errstate(invalid="ignore", divide="ignore"):
        f = np.where(d > 0, want / d, 1.0)
    out = cov * np.outer(f, f)
    zero = d == 0
    out[zero, :] = floor[zero, :]
    out[:, zero] = floor[:, zero]
    return out


def resample_counts(problem, rng):
    """Bootstrap multiplicity of each trace: within each (folder, v0 group, particle), its traces (one per
    repetition) drawn with replacement."""
    counts = np.zeros(problem.tr_folder.size)
    cells = {}
    for j in range(problem.tr_folder.size):
        cells.setdefault((problem.tr_folder[j], problem.tr_group[j], problem.tr_particle[j]), []).append(j)
    for members in cells.values():
        pick = rng.integers(0, len(members), len(members))
        np.add.at(counts, np.asarray(members)[pick], 1)
    return counts


def _replicates(args):
    """Some bootstrap replicates (one worker task): each refits the resampled problem by Gauss-Newton steps
    with the full fit's Jacobian held fixed (rows weighted by the resampling), the residuals simulated anew at
    every step, from the full fit's optimum; returns the optima and whether each converged."""
    problem, x_best, J, counts_list = args
    lo, hi = problem.bounds()
    n_data = problem.t.size
    out = []
    for counts in counts_list:
        p = _model.Problem(**{**problem.__dict__, "counts": counts})
        wrow = np.ones(J.shape[0])
        wrow[:n_data] = np.sqrt(counts[problem.trace])
        Jb = J * wrow[:, None]
        x = np.array(x_best, dtype=float)
        ok = False
        for _ in range(BOOTSTRAP_STEPS):
            r = p.residuals(x, evaluate(p, [x])[0])
            r = np.where(np.isfinite(r), r, 1e3)
            dx = np.linalg.lstsq(Jb, -r, rcond=None)[0]
            x_new = np.clip(x + dx, lo, hi)
            step = np.max(np.abs(x_new - x))
            x = x_new
            if step < 1e-6:
                ok = True
                break
        out.append((x, ok))
    return out


#: Gauss-Newton steps at most per bootstrap replicate (each one evaluation; 2-3 suffice near a good fit).
BOOTSTRAP_STEPS = 4


def bootstrap(problem, x_best, n, executor=None, *, J=None, seed=0):
    """``n`` bootstrap replicates of the fit: repetitions resampled with replacement within each particle of
    each v0 group (:func:`resample_counts`), each refitted from the optimum (:func:`_replicates`); replicates run
    as tasks on ``executor``, a few per task.

    Parameters
    ----------
    problem : Problem
    x_best : ndarray
        The full fit's optimum (internal units).
    n : int
    executor : Executor, optional
    J : ndarray, optional
        The full fit's Jacobian at ``x_best`` (:func:`fit_problem`'s ``"J"``; computed when None).
    seed : int

    Returns
    -------
    xs : ndarray, shape (n, k)
        The replicates' optima (internal units).
    n_converged : int
    """
    rng = np.random.default_rng(seed)
    x_best = np.asarray(x_best, dtype=float)
    if J is None:
        J = _Objective(problem, executor).jac(x_best)
    counts = [resample_counts(problem, rng) for _ in range(n)]
    n_tasks = 1 if executor is None or not executor.parallel else min(n, 2 * executor.workers)
    parts = [counts[k::n_tasks] for k in range(n_tasks)]
    tasks = [(problem, x_best, J, part) for part in parts if part]
    outs = executor.map(_replicates, tasks) if executor is not None else [_replicates(t) for t in tasks]
    xs = np.empty((n, x_best.size))
    conv = 0
    for k, part in enumerate(outs):
        for i, (x, ok) in enumerate(part):
            xs[k + i * n_tasks] = x
            conv += int(ok)
    return xs, conv


def ci95_from(value, se, samples=None, extra_se=0.0):
    """95 % interval: the bootstrap percentiles when ``samples`` are given (each side widened in quadrature by
    ``1.96 extra_se``, an error the replicates cannot see), else value +- 1.96 stderr (``se``, the total)."""
    if samples is not None and len(samples) >= 10:
        lo, hi = np.percentile(samples, [2.5, 97.5])
        w = 1.96 * float(extra_se)
        return [float(value - math.hypot(value - lo, w)), float(value + math.hypot(hi - value, w))]
    if not math.isfinite(se):
        return [float("nan"), float("nan")]
    return [float(value - 1.96 * se), float(value + 1.96 * se)]
