"""Hand-made shots for the ldvkit.align tests: an exact two-body Hertz trigger pulse (a known answer)."""
import numpy as np

from ldvkit.shot import Shot

DT = 1e-6


def _two_body_hertz(T=70e-6):
    """Exact Hertz impact of two free spheres: F/F_max(tau) from delta'' = -k delta^{3/2} (known answer).

    Nondimensional: v0 = 1, maximum compression 1, so k = 5/4; the contact lasts 2.943 (in units
    delta_m / v0), scaled here to `T`.
    """
    from scipy.integrate import solve_ivp
    k = 1.25
    sol = solve_ivp(lambda _, y: [y[1], -k * max(y[0], 0.0) ** 1.5], (0.0, 2.95), [0.0, 1.0], method="DOP853",
                    rtol=1e-12, atol=1e-14, dense_output=True)
    scale = 2.9432 / T

    def force(tau):
        tau = np.asarray(tau, dtype=float)
        x = np.clip(tau * scale, 0.0, 2.9432)
        d = np.clip(sol.sol(x)[0], 0.0, None)
        return np.where(tau > 0, d ** 1.5, 0.0)
    return force


_FORCE = _two_body_hertz()


def hertz_pulse(t, t0, amp=4.0):
    """A Hertz contact pulse (two-body impact, 70 us long) of peak `amp`, first contact at t0."""
    return amp * _FORCE(t - t0)

def make_shot(t0=0.37e-6, *, n_pre=200, n=2000, noise=0.0, polarity=1, dtype=np.float64, seed=0, ldv=None):
    rng = np.random.default_rng(seed)
    t = (np.arange(n) - n_pre) * DT
    trig = polarity * hertz_pulse(t, t0) + noise * rng.standard_normal(n)
    v = np.zeros(n) if ldv is None else ldv(t)
    return Shot(t, {"ldv": v.astype(dtype), "trigger": trig.astype(dtype)},
                meta={"trigger_channel": "trigger", "ldv_channel": "ldv", "particle": 1, "repetition": 1,
                      "angle_deg": 45.0, "scale_m_s_per_V": 0.125, "striker_velocity_m_s": 0.94, "source": "a.csv"})
