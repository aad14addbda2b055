"""Benchmark and accuracy table of the sim integrators (prints what benchmarks/README.md records).

Run:  python benchmarks/bench_sim.py [--repeat 3] [--quick] [--dissipation | --ledger]

1. The paper's setup (R1, 300 beads, 20 ms, dt = 1e-7 s, v0 = 0.94 m/s): ``sim.simulate`` with each
   method (best of ``--repeat``, JIT cache warm), side by side with a plain vectorised numpy RK4 and
   ``scipy.integrate.solve_ivp`` (DOP853) on the same chain; those two run a shorter t_end and are
   scaled linearly to 20 ms (stated in the output).
2. Total-energy error of the four paper chains at dt = 1e-7 s, and the largest tried dt (dividing
   1 us) that brings each below 1e-8.
3. The dissipative laws (``dissipation=sim.Dissipation(...)``, coefficients giving e_HH = 0.99 at 0.94 m/s;
   the power law also at p = 1.7, off the quarter exponents: its exp/log kernel) side by side with the
   lossless rk4 on the same setup, interleaved: time, ratio, the ledger error max|E + W - E0|/E0 and W/E0 at
   20 ms. ``--dissipation`` runs only this part.
4. ``--ledger`` (only this part, no timing): where the dissipative ledger's error comes from on the same setup.
   The power law's error against p at dt = 1e-7 s and p = 1.7 at dt = 5e-8 s (the integrator's truncation at
   contact events, not the any-p |d'|^p: the any-p path is also run at p = 1.75), and the motion front the
   kernels track (last body not exactly at rest) for the lossless run, the dashpot and Kuwabara-Kono, with the share
   of the tracked contacts that are closed (in compression) at a sample.
"""

import argparse
import time

import numpy as np
from scipy.integrate import solve_ivp

import sim
from sim import _kernels
from sim.result import _system
from _machine import machine         # benchmarks/_machine.py (the script's folder is on sys.path)

T_END = 20e-3
DT = 1e-7
V0 = 0.94


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def numpy_system(chain, striker):
    m, beta, off, fext, c, mask = _system(chain, striker, None, None, None)
    return m, beta


def numpy_rk4(chain, striker, t_end, dt, y0):
    """Plain vectorised numpy RK4 on the same equations (striker + beads + walls), from state y0."""
    m, beta = numpy_system(chain, striker)
    k = m.size
    invm = 1.0 / m

    def acc(u):
        p = np.concatenate([[0.0], u, [0.0]])
        d = np.maximum(p[:-1] - p[1:], 0.0)
        f = beta * d * np.sqrt(d)
        return (f[:-1] - f[1:]) * invm

    u = y0[:k].copy()
    v = y0[k:].copy()
    for _ in range(int(round(t_end / dt))):
        a1 = acc(u)
        a2 = acc(u + 0.5 * dt * v)
        a3 = acc(u + 0.5 * dt * v + 0.25 * dt * dt * a1)
        a4 = acc(u + dt * v + 0.5 * dt * dt * a2)
        u = u + dt * v + dt * dt / 6.0 * (a1 + a2 + a3)
        v = v + dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)
    return u, v


def energy(chain, striker, u, v):
    m, beta = numpy_system(chain, striker)
    p = np.concatenate([[0.0], u, [0.0]])
    d = np.maximum(p[:-1] - p[1:], 0.0)
    return 0.5 * np.sum(m * v * v) + 0.4 * np.sum(beta * d * d * np.sqrt(d))


def scipy_dop853(chain, striker, t_end, rtol, y0):
    m, beta = numpy_system(chain, striker)
    k = m.size
    invm = 1.0 / m

    def rhs(t, y):
        p = np.concatenate([[0.0], y[:k], [0.0]])
        d = np.maximum(p[:-1] - p[1:], 0.0)
        f = beta * d * np.sqrt(d)
        return np.concatenate([y[k:], (f[:-1] - f[1:]) * invm])

    sol = solve_ivp(rhs, (0.0, t_end), y0, method="DOP853", rtol=rtol, atol=1e-14)
    return sol


def kernel_time(chain, method, track, repeat):
    """The bare kernel (no Python layer), with and without static-front tracking."""
    striker = sim.Striker(V0).resolved(chain)
    m, beta, off, fext, c, mask = _system(chain, striker, None, None, None)
    k = m.size
    invm = np.zeros(k + 2)
    invm[1:-1] = 1.0 / m
    fe = np.zeros(k + 2)
    n_t = int(round(T_END * 1e6)) + 1
    ou = np.empty((k, n_t))
    ov = np.empty((k, n_t))
    kern = {"rk4": _kernels.run_rk4, "rkn4": _kernels.run_rkn4, "verlet": _kernels.run_verlet}[method]
    h = 1e-6 / {"rk4": 10, "rkn4": 8, "verlet": 10}[method]
    n_sub = int(round(1e-6 / h))

    def go():
        u = np.zeros(k + 2)
        v = np.zeros(k + 2)
        v[1] = V0
        kern(u, v, beta, off, fe, invm, h, n_sub, n_t - 1, ou, ov, 1, track)

    return best(go, repeat)[0]


DISSIPATION = {
    "dashpot c=4.449": sim.Dissipation("dashpot", c=4.449),
    "kuwabara-kono A=1.05e-7": sim.Dissipation("kuwabara-kono", A=1.05e-7),
    "hunt-crossley alpha=0.01075": sim.Dissipation("hunt-crossley", alpha=0.01075),
    "power gamma=5.207 p=1.75": sim.Dissipation("power", gamma=5.207, p=1.75),
    "power gamma=5.207 p=1.7 (exp/log)": sim.Dissipation("power", gamma=5.207, p=1.7),
    "hysteretic eps=0.9801": sim.Dissipation("hysteretic", eps=0.9801),
    "drag tau=20ms": sim.Dissipation(None, drag_tau=0.02),
    "kuwabara-kono + drag": sim.Dissipation("kuwabara-kono", A=1.05e-7, drag_tau=0.02),
    "dashpot + drag": sim.Dissipation("dashpot", c=4.449, drag_tau=0.02),
}


def dissipation_table(repeat):
    """Part 3: each law against the lossless rk4 (sim.simulate, R1, 300 beads, 20 ms, dt = 1e-7 s)."""
    chain = sim.paper_chain("R1", 300)
    configs = {"lossless rk4": None, **DISSIPATION}
    times = {k: [] for k in configs}
    info = {}
    for law in configs.values():  # a law with drag is not in sim.warmup(): compile or load its kernel untimed
        sim.simulate(sim.paper_chain("R1", 4), 2e-6, dissipation=law)
    for _ in range(repeat):  # interleaved, so load changes hit every variant alike
        for name, law in configs.items():
            t = time.perf_counter()
            res = sim.simulate(chain, T_END, sim.Striker(V0), dt=DT, dissipation=law)
            times[name].append(time.perf_counter() - t)
            w = res.dissipated_energy()[-1] / res.total_energy()[0]
            info[name] = (res.energy_error(), w)
    ref = min(times["lossless rk4"])
    print(f"\n== dissipative laws: R1, 300 beads, {T_END * 1e3:g} ms, dt = {DT:g} s, v0 = {V0} m/s; best of {repeat}, "
          "interleaved ==")
    print(f"{'law':<34}{'time [s]':>10}{'vs lossless':>13}{'ledger error':>15}{'W/E0 @20ms':>12}")
    for name, tl in times.items():
        err, w = info[name]
        print(f"{name:<34}{min(tl):>10.3f}{min(tl) / ref:>13.2f}{err:>15.2e}{w:>12.3f}"
              f"   (median {np.median(tl):.3f} s)")


def ledger_table():
    """Part 4: the ledger error's sources (no timing)."""
    chain = sim.paper_chain("R1", 300)
    orig = _kernels.lossy_kernel

    def run(law, dt=DT, any_p=False):
        _kernels.lossy_kernel = (lambda code, q4=0: orig(code, 0)) if any_p else orig  # q4 = 0: the any-p path
        try:
            return sim.simulate(chain, T_END, sim.Striker(V0), dt=dt, dissipation=law, sample_rate=1e5)
        finally:
            _kernels.lossy_kernel = orig

    print(f"\n== ledger max|E + W - E0|/E0: R1, 300 beads, {T_END * 1e3:g} ms, v0 = {V0} m/s, sampled at 100 kHz ==")
    for pw, dt, any_p in ((1.5, DT, False), (1.6, DT, True), (1.7, DT, True), (1.75, DT, False), (1.75, DT, True),
                          (2.0, DT, False), (1.7, DT / 2, True)):
        res = run(sim.Dissipation("power", gamma=5.207, p=pw), dt, any_p)
        path = "any-p |d'|^p" if any_p or (4 * pw) % 1 else "quarter exponents"
        print(f"power gamma=5.207 p={pw:<5} dt={dt:.0e} s  ({path:<17}) {res.energy_error():.2e}")
    print("\n== motion front (last body not exactly at rest; the kernels process it + 5) ==")
    print(f"{'run':<26}{'mean':>7}{'at 2 ms':>9}{'4 ms':>6}{'8 ms':>6}{'subnormal samples':>20}"
          f"{'closed contacts':>18}")
    for name, law in (("lossless", None), ("dashpot c=4.449", sim.Dissipation("dashpot", c=4.449)),
                      ("kuwabara-kono A=1.05e-7", sim.Dissipation("kuwabara-kono", A=1.05e-7))):
        res = sim.simulate(chain, T_END, sim.Striker(V0), dt=DT, dissipation=law, sample_rate=1e5)
        moving = (res.u != 0) | (res.v != 0)
        front = (np.arange(1, moving.shape[0] + 1)[:, None] * moving).max(axis=0)
        sub = sum(int(np.count_nonzero((np.abs(x) < np.finfo(float).tiny) & (x != 0))) for x in (res.u, res.v))
        u = np.vstack([res.striker_u[None], res.u])           # the striker is body 1: contact j joins j and j + 1
        tracked = np.arange(u.shape[0] - 1)[:, None] <= front[None, :] + 5
        closed = (u[:-1] - u[1:] > 0)[tracked].mean()        # share of the tracked bead-bead contacts in compression
        print(f"{name:<26}{front.mean():>7.1f}{front[200]:>9}{front[400]:>6}{front[800]:>6}{sub:>20}{closed:>17.0%}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="skip the dt search")
    ap.add_argument("--dissipation", action="store_true", help="only part 3 (the dissipative laws)")
    ap.add_argument("--ledger", action="store_true", help="only part 4 (the ledger's sources; no timing)")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    print(f"numba {__import__('numba').__version__}, numpy {np.__version__}")
    t = time.perf_counter()
    sim.warmup()
    print(f"sim.warmup() (JIT compile or cache load): {time.perf_counter() - t:.2f} s")
    if args.dissipation:
        dissipation_table(args.repeat)
        return
    if args.ledger:
        ledger_table()
        return

    chain = sim.paper_chain("R1", 300)
    striker = sim.Striker(V0).resolved(chain)
    n_steps = int(round(T_END / DT))
    print(f"\n== R1, 300 beads, {T_END * 1e3:g} ms, v0 = {V0} m/s, samples at 1 MHz; best of {args.repeat} ==")
    print(f"{'method':<34}{'dt [s]':>10}{'time [s]':>11}{'vs rk4':>9}{'energy error':>15}")
    configs = [("rk4", DT), ("rkn4", DT), ("rkn4", 1.25e-7), ("verlet", DT)]
    times = {c: [] for c in configs}
    ktimes = {(m, tr): [] for m in ("rk4", "rkn4") for tr in (True, False)}
    errs = {}
    for _ in range(args.repeat):  # interleaved, so load changes hit every variant alike
        for method, dt in configs:
            t = time.perf_counter()
            res = sim.simulate(chain, T_END, sim.Striker(V0), dt=dt, method=method)
            times[(method, dt)].append(time.perf_counter() - t)
            errs[(method, dt)] = res.energy_error()
        for key in ktimes:
            ktimes[key].append(kernel_time(chain, key[0], key[1], 1))
    rows = {c: min(v) for c, v in times.items()}
    ref = rows[("rk4", DT)]
    for (method, dt), tt in rows.items():
        print(f"{'sim.simulate ' + method:<34}{dt:>10.3g}{tt:>11.3f}{tt / ref:>9.2f}{errs[(method, dt)]:>15.2e}"
              f"   (median {np.median(times[(method, dt)]):.3f} s)")
    for (method, track), tl in ktimes.items():
        kt = min(tl)
        label = f"kernel {method} ({'front tracking' if track else 'all beads every step'})"
        dt = DT if method == "rk4" else 1.25e-7
        print(f"{label:<34}{dt:>10.3g}{kt:>11.3f}{kt / ref:>9.2f}{'':>15}   (median {np.median(tl):.3f} s)")

    # numpy and scipy run a 0.5 ms window from the sim state at 10 ms (the whole chain in motion,
    # so step sizes are representative), scaled linearly to 20 ms
    t0, window = 10e-3, 0.5e-3
    ref = sim.simulate(chain, t0, sim.Striker(V0), dt=DT)
    y0 = np.concatenate([[ref.striker_u[-1]], ref.u[:, -1], [ref.striker_v[-1]], ref.v[:, -1]])
    k = chain.n_beads + 1
    e0 = 0.5 * striker.mass * V0**2
    e_start = energy(chain, striker, y0[:k], y0[k:])
    print(f"(numpy and solve_ivp: a {window * 1e3:g} ms window from the sim state at {t0 * 1e3:g} ms, "
          f"time scaled x{T_END / window:g}; error = |E(end) - E(start)| / E0 over the window)")
    tt, (u, v) = best(lambda: numpy_rk4(chain, striker, window, DT, y0), 1)
    err_np = abs(energy(chain, striker, u, v) - e_start) / e0
    scaled = tt * T_END / window
    print(f"{'numpy RK4 (vectorised)':<34}{DT:>10.3g}{scaled:>11.2f}{scaled / rows[('rk4', DT)]:>9.1f}"
          f"{err_np:>15.2e}   (window took {tt:.2f} s)")
    for rtol in (1e-8, 1e-11):
        tt, sol = best(lambda: scipy_dop853(chain, striker, window, rtol, y0), 1)
        err_sp = abs(energy(chain, striker, sol.y[:k, -1], sol.y[k:, -1]) - e_start) / e0
        scaled = tt * T_END / window
        print(f"{'solve_ivp DOP853 rtol=%g' % rtol:<34}{'adapt.':>10}{scaled:>11.1f}"
              f"{scaled / rows[('rk4', DT)]:>9.0f}{err_sp:>15.2e}   (window took {tt:.2f} s, "
              f"{sol.t.size - 1} steps, {sol.nfev} f-evals)")
    print(f"contacts x stages per rk4 run: {n_steps * 4 * chain.n_contacts(striker) / 1e9:.3f} G "
          f"-> {rows[('rk4', DT)] / (n_steps * 4 * chain.n_contacts(striker)) * 1e9:.2f} ns per contact evaluation")

    print("\n== Total-energy error max|E - E0|/E0 over 20 ms, 300 beads, v0 = 0.94 m/s ==")
    print(f"{'case':<6}{'rk4 @1e-7':>12}{'rkn4 @1e-7':>12}{'rkn4 @1.25e-7':>15}"
          f"{'rk4 dt<1e-8':>14}{'(error)':>10}{'rkn4 dt<1e-8':>14}{'(error)':>10}")
    candidates = [1.25e-7, 1e-7, 1e-6 / 12, 1e-6 / 16, 1e-6 / 20, 1e-6 / 25, 1e-6 / 32, 1e-6 / 40, 1e-6 / 50]
    for case in ("AR1", "R1", "AR2", "R2"):
        ch = sim.paper_chain(case, 300)
        errs = {}
        for method, dt in (("rk4", 1e-7), ("rkn4", 1e-7), ("rkn4", 1.25e-7)):
            errs[(method, dt)] = sim.simulate(ch, T_END, sim.Striker(V0), dt=dt, method=method).energy_error()
        found = {}
        if not args.quick:
            for method in ("rk4", "rkn4"):
                found[method] = ("none", float("nan"))
                for dt in candidates:
                    e = errs.get((method, dt))
                    if e is None:
                        e = sim.simulate(ch, T_END, sim.Striker(V0), dt=dt, method=method).energy_error()
                    if e < 1e-8:
                        found[method] = (f"{dt:.3g}", e)
                        break
        line = (f"{case:<6}{errs[('rk4', 1e-7)]:>12.2e}{errs[('rkn4', 1e-7)]:>12.2e}"
                f"{errs[('rkn4', 1.25e-7)]:>15.2e}")
        for method in ("rk4", "rkn4"):
            if method in found:
                line += f"{found[method][0]:>14}{found[method][1]:>10.1e}"
        print(line, flush=True)
    dissipation_table(args.repeat)
    n, nt = 1000, 50001
    print(f"\nmemory: a {n}-bead, 50 ms run at 1 MHz stores 2 x {n} x {nt} x 8 B = {2 * n * nt * 8 / 1e9:.2f} GB")


if __name__ == "__main__":
    main()
