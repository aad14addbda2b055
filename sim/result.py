"""Simulation result: sampled motion, contact forces, energies, Hertz rescaling and HDF5 I/O."""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass, replace
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from .chain import CHROME_STEEL, Chain, Material
from .dissipation import LAWS, Dissipation, contact_forces
from .scaling import hertz_factors

__all__ = ["Striker", "Result", "load_result", "FORMAT_VERSION"]

#: Version of the HDF5 layout written by :meth:`Result.save`.
FORMAT_VERSION = 1


@dataclass(frozen=True)
class Striker:
    """The impacting sphere. It is not a particle: it has its own fields in a Result.

    Parameters
    ----------
    velocity : float, m/s
        Impact velocity v0 (> 0), toward the chain.
    radius : float, m, optional
        None: the same as bead 1 (resolved by :func:`sim.simulate`).
    mass : float, kg, optional
        None: the sphere mass from ``radius`` and ``material``.
    material : Material, optional
        None: the chain's material (resolved by :func:`sim.simulate`); CHROME_STEEL for ``mass``
        before that.

    Attributes
    ----------
    mass : float or None, kg
        Resolved from radius and material when a radius is known.
    """

    velocity: float = 0.94
    radius: float | None = None
    mass: float | None = None
    material: Material | None = None

    def __post_init__(self):
        v = _finite(self.velocity, "striker velocity", "m/s")
        if v <= 0:
            raise ValueError(f"striker velocity={self.velocity!r} m/s; need > 0")
        object.__setattr__(self, "velocity", v)
        if self.radius is not None:
            r = _finite(self.radius, "striker radius", "m")
            if r <= 0:
                raise ValueError(f"striker radius={self.radius!r} m; need > 0")
            object.__setattr__(self, "radius", r)
        if self.mass is not None:
            m = _finite(self.mass, "striker mass", "kg")
            if m <= 0:
                raise ValueError(f"striker mass={self.mass!r} kg; need > 0")
            object.__setattr__(self, "mass", m)
        elif self.radius is not None:
            mat = self.material if self.material is not None else CHROME_STEEL
            object.__setattr__(self, "mass", float(mat.sphere_mass(self.radius)))

    @property
    def kinetic_energy(self):
        """The striker's kinetic energy at the impact, ``E0 = 1/2 M0 v0^2``, J (None while its mass is unknown)."""
        return None if self.mass is None else 0.5 * self.mass * self.velocity ** 2

    def resolved(self, chain):
        """A copy with radius (bead 1's), material (the chain's) and mass filled in."""
        radius = self.radius if self.radius is not None else float(chain.radii[0])
        material = self.material if self.material is not None else chain.material
        mass = self.mass if self.mass is not None else float(material.sphere_mass(radius))
        return Striker(velocity=self.velocity, radius=radius, mass=mass, material=material)


def _finite(x, name, unit):
    try:
        val = float(x)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}={x!r} is not a number ({unit})") from e
    if not math.isfinite(val):
        raise ValueError(f"{name}={x!r} {unit}; need a finite value")
    return val


def _contact_mask(chain, has_striker):
    """Which of the K+1 padded contacts exist (left wall, internal..., right wall)."""
    k = chain.n_beads + int(has_striker)
    mask = np.ones(k + 1, dtype=bool)
    mask[0] = chain.wall_left
    mask[k] = chain.wall_right
    return mask


def _system(chain, striker, initial_gap, precompression, damping):
    """Padded arrays for the kernels.

    Returns ``m`` (K,), ``beta`` (K+1,), ``off`` (K+1,), ``fext`` (K,), ``c`` (K+1,) and the
    contact mask (K+1,), bodies ordered striker (if any) then beads.
    """
    has = striker is not None
    k = chain.n_beads + int(has)
    m = np.empty(k)
    if has:
        m[0] = striker.mass
    m[int(has):] = chain.masses
    mask = _contact_mask(chain, has)
    beta = np.zeros(k + 1)
    beta[mask] = chain.contact_beta(striker)
    off = np.zeros(k + 1)
    if initial_gap is not None:
        off[mask] = -np.asarray(initial_gap, dtype=float)
    fext = np.zeros(k)
    if precompression:
        f0 = float(precompression)
        pre = mask.copy()
        if has:
            pre[1] = False  # the striker contact starts just touching
        off[pre] += (f0 / beta[pre]) ** (2.0 / 3.0)
        if not chain.wall_left:
            fext[int(has)] += f0
        if not chain.wall_right:
            fext[k - 1] -= f0
    c = np.zeros(k + 1)
    if damping is not None:
        c[mask] = damping
    return m, beta, off, fext, c, mask


def _ldvkit_version():
    try:
        return version("ldvkit")
    except PackageNotFoundError:
        return "unknown"


class Result:
    """Sampled motion of a simulated chain (SI units, time on the last axis).

    Attributes
    ----------
    t : ndarray, shape (n_t,), s
        Sample times; t = 0 is the impact (striker touching bead 1 with velocity v0).
    u, v : ndarray, shape (n_beads, n_t), m and m/s
        Bead displacements and velocities, positive toward the far end; bead 1 is row 0.
    striker_u, striker_v : ndarray, shape (n_t,), or None
        Striker displacement and velocity (None for ``striker=None`` runs).
    chain : Chain
    striker : Striker or None
        The resolved striker (radius, mass, material filled in).
    v0 : float or None, m/s
        Striker velocity.
    damping : None, float or ndarray, N s/m
        Dashpot coefficient per contact (DESIGN order) or one for all; None when off (and for the other laws).
    dissipation : Dissipation or None
        The contact law and drag of the run (a scalar ``damping`` is ``Dissipation("dashpot", c=damping)``;
        a per-contact ``damping`` array has ``dissipation`` None).
    dt : float, s
        Integration step actually used (it divides ``1 / sample_rate``).
    method : str
    sample_rate : float, Hz
    initial_gap : ndarray, shape (n_contacts,), m, or None
    precompression : float or None, N
    """

    def __init__(self, t, u, v, striker_u, striker_v, chain, striker, *, dt, method, sample_rate,
                 damping=None, initial_gap=None, precompression=None, dissipation=None, dissipated=None):
        if dissipation is not None and not isinstance(dissipation, Dissipation):
            raise ValueError(f"dissipation must be a sim.Dissipation or None, got {type(dissipation).__name__}")
        if dissipation is None and damping is not None and np.ndim(damping) == 0:
            dissipation = Dissipation("dashpot", c=float(damping))
        if damping is None and dissipation is not None and dissipation.law == "dashpot":
            damping = dissipation.c
        self.t = t
        self.u = u
        self.v = v
        self.striker_u = striker_u
        self.striker_v = striker_v
        self.chain = chain
        self.striker = striker
        self.dt = float(dt)
        self.method = str(method)
        self.sample_rate = float(sample_rate)
        self.damping = damping
        self.initial_gap = None if initial_gap is None else np.asarray(initial_gap, dtype=float)
        self.precompression = None if not precompression else float(precompression)
        self.dissipation = dissipation
        self._dissipated = None if dissipated is None else np.asarray(dissipated, dtype=float)
        self._energy_error = None

    # ------------------------------------------------------------------ derived
    @property
    def v0(self):
        """Striker impact velocity (m/s), or None without a striker."""
        return None if self.striker is None else self.striker.velocity

    @property
    def E0(self):
        """The striker's kinetic energy at the impact, ``1/2 M0 v0^2``, J (None without a striker)."""
        return None if self.striker is None else self.striker.kinetic_energy

    @property
    def n_t(self):
        return self.t.size

    def view(self, beads=None, samples=None):
        """The same run restricted to some beads and samples, sharing the arrays (numpy views, nothing copied).

        Parameters
        ----------
        beads : slice, optional
            Consecutive beads (0-based, step 1), e.g. ``slice(9, 12)`` for beads 10..12; default all. A sub-chain
            keeps the striker only if it starts at bead 1 and each wall only at its own end, so its
            :meth:`forces` and :meth:`particle_energy` are those of the beads' own contacts (the contacts
            to beads left out are not in it).
        samples : slice, optional
            Samples (any step), e.g. ``slice(i, i + 1)`` for one sample; default all.

        Returns
        -------
        Result
            ``t``, ``u``, ``v``, ``striker_u``, ``striker_v`` are views of this result's arrays.

        Raises
        ------
        ValueError
            A selection that is not a slice (an index array would copy), a bead slice with a step or no bead,
            or a bead selection of a run with initial gaps or precompression (their static loads belong to the
            whole chain).

        Examples
        --------
        >>> import numpy as np, sim
        >>> r = sim.simulate(sim.paper_chain("AR1", 10), t_end=1e-4)
        >>> w = r.view(beads=slice(2, 5), samples=slice(0, 50))
        >>> w.u.shape, w.chain.n_beads, np.shares_memory(w.v, r.v)
        ((3, 50), 3, True)
        """
        for name, sel in (("beads", beads), ("samples", samples)):
            if sel is not None and not isinstance(sel, slice):
                raise ValueError(f"Result.view({name}={sel!r}): need a slice (an index array would copy the data)")
        s = slice(None) if samples is None else samples
        chain, striker, damping = self.chain, self.striker, self.damping
        b = slice(None)
        if beads is not None:
            first, stop, step = beads.indices(self.chain.n_beads)
            if step != 1 or stop <= first:
                raise ValueError(f"Result.view(beads={beads!r}): need consecutive beads (step 1, at least one) of "
                                 f"the {self.chain.n_beads}")
            if (first, stop) != (0, self.chain.n_beads):
                if self.precompression or (self.initial_gap is not None and np.any(self.initial_gap != 0)):
                    raise ValueError("Result.view(beads=...) refuses a run with initial_gap or precompression "
                                     "(their static loads belong to the whole chain)")
                b = slice(first, stop)
                ch = self.chain
                chain = Chain(ch.radii[b], ch.material, wall_left=ch.wall_left and first == 0,
                              wall_right=ch.wall_right and stop == ch.n_beads, masses=ch.masses[b])
                striker = self.striker if first == 0 else None
                if damping is not None and np.ndim(damping) > 0:          # per contact, DESIGN order
                    mask = _contact_mask(ch, self.striker is not None)
                    c = np.zeros(mask.size)
                    c[mask] = damping
                    k0 = int(self.striker is not None)
                    lo = first + k0 if first > 0 else 0          # padded contact before the sub-chain's first body
                    sub = c[lo:stop + k0 + 1]                    # ... to the one after its last
                    damping = sub[_contact_mask(chain, striker is not None)]
        keep_striker = striker is not None
        dissipated = None
        if self._dissipated is not None and b == slice(None):
            dissipated = self._dissipated[s]
        out = Result(self.t[s], self.u[b, s], self.v[b, s], self.striker_u[s] if keep_striker else None,
                     self.striker_v[s] if keep_striker else None, chain, striker, dt=self.dt, method=self.method,
                     sample_rate=self.sample_rate, damping=damping,
                     initial_gap=self.initial_gap if b == slice(None) else None,
                     precompression=self.precompression if b == slice(None) else None,
                     dissipation=self.dissipation, dissipated=dissipated)
        return out

    @property
    def dissipative(self):
        """True for a run with a dissipation law, drag or damping (even with zero coefficients)."""
        return self.damping is not None or self.dissipation is not None

    def dissipated_energy(self):
        """Work dissipated since t = 0, J, integrated in the kernel with the RK4 stages of the motion.

        ``W(t) = int_0^t [sum_contacts (F - F_hertz) d' + sum_bodies m v^2 / tau] dt``, so that
        ``total_energy() + dissipated_energy()`` stays at E(0) (see :meth:`energy_error`).

        Returns
        -------
        W : ndarray, shape (n_t,), J
            Zeros for a lossless run.

        Raises
        ------
        ValueError
            For a dissipative Result built without its recorded work (e.g. by hand from arrays).
        """
        if self._dissipated is not None:
            return self._dissipated
        if self.dissipative:
            raise ValueError("this dissipative Result carries no recorded dissipated work (it was built without "
                             "dissipated=); re-run sim.simulate")
        return np.zeros(self.n_t)

    def _system(self):
        return _system(self.chain, self.striker, self.initial_gap, self.precompression, self.damping)

    def _bodies(self):
        """(K, n_t) displacement and velocity of every body, striker first."""
        if self.striker is None:
            return self.u, self.v
        return np.vstack([self.striker_u[None, :], self.u]), np.vstack([self.striker_v[None, :], self.v])

    def _compressions(self):
        """Padded contact compressions d (K+1, n_t), m, and the system arrays."""
        su, sv = self._bodies()
        m, beta, off, fext, c, mask = self._system()
        k = su.shape[0]
        pad = np.zeros((k + 2, su.shape[1]))
        pad[1:-1] = su
        d = pad[:-1] - pad[1:] + off[:, None]
        return d, su, sv, m, beta, off, fext, c, mask

    def forces(self, contacts=None):
        """Contact forces, N, compressive positive.

        Parameters
        ----------
        contacts : sequence of int, optional
            Rows to compute (indices into the DESIGN order below); default all. Only those contacts are
            evaluated (cheaper on a long record).

        Returns
        -------
        F : ndarray, shape (n_contacts, n_t) (or (len(contacts), n_t)), N
            Rows in DESIGN order: left wall (if any), striker-bead 1 (if a striker), bead 1-2, ...,
            bead N-right wall (if any). ``beta * [d]_+**1.5`` plus, with damping, the dashpot
            ``c * (relative velocity)`` on closed contacts, the total clipped at zero; with another
            law, its force (:mod:`sim.dissipation`; the hysteretic law unloads where the sampled
            compression rate is negative).
        """
        if contacts is not None:
            return self._some_forces(contacts)
        d, su, sv, m, beta, off, fext, c, mask = self._compressions()
        if not self.dissipative:
            dp = np.maximum(d, 0.0)
            return (beta[:, None] * dp * np.sqrt(dp))[mask]
        padv = np.zeros((su.shape[0] + 2, su.shape[1]))
        padv[1:-1] = sv
        dd = padv[:-1] - padv[1:]
        f = contact_forces(self.dissipation, d, dd, beta[:, None], damping=c[:, None])
        return f[mask]

    def _some_forces(self, contacts):
        """:meth:`forces` rows ``contacts`` only (the same arithmetic, row by row)."""
        m, beta, off, fext, c, mask = self._system()
        rows = np.flatnonzero(mask)[np.asarray(contacts, dtype=int)]      # padded contact j joins bodies j, j+1
        k = m.size
        out = np.empty((rows.size, self.n_t))
        for r, j in enumerate(rows):
            ul, vl = self._body(j - 1) if j > 0 else (0.0, 0.0)
            ur, vr = self._body(j) if j < k else (0.0, 0.0)
            d = ul - ur + off[j]
            if self.dissipative:
                out[r] = contact_forces(self.dissipation, d, vl - vr, beta[j], damping=c[j])
            else:
                dp = np.maximum(d, 0.0)
                out[r] = beta[j] * dp * np.sqrt(dp)
        return out

    def _body(self, i):
        """(u, v) of body ``i`` (0-based, striker first), each (n_t,)."""
        if self.striker is not None:
            if i == 0:
                return self.striker_u, self.striker_v
            i -= 1
        return self.u[i], self.v[i]

    def particle_energy(self):
        """Energy of each bead, J (paper supplement eq. S4).

        ``E_n = 1/2 M_n v_n^2 + 1/5 beta [u_{n-1}-u_n]_+^{5/2} + 1/5 beta [u_n-u_{n+1}]_+^{5/2}``:
        each bead gets half of each of its contacts (the striker and wall contacts included), so
        the sum over beads misses half of the striker and wall contact energy.

        Returns
        -------
        E : ndarray, shape (n_beads, n_t), J
        """
        d, su, sv, m, beta, off, fext, c, mask = self._compressions()
        dp = np.maximum(d, 0.0)
        half = 0.2 * beta[:, None] * dp * dp * np.sqrt(dp)  # (K+1, n_t)
        e = 0.5 * m[:, None] * sv**2 + half[:-1] + half[1:]
        return e[int(self.striker is not None):]

    def total_energy(self):
        """Total mechanical energy, J: kinetic (beads and striker) + full potential of every contact.

        With precompression the static potential at u = 0 is subtracted (and the work of the
        static end loads included), so E(0) is the injected kinetic energy. Sums are
        compensated (Neumaier).

        Returns
        -------
        E : ndarray, shape (n_t,), J
        """
        su, sv = self._bodies()
        m, beta, off, fext, c, mask = self._system()
        dp0 = np.maximum(off, 0.0)
        e_static = float(np.sum(0.4 * beta * dp0 * dp0 * np.sqrt(dp0)))
        out = np.empty(su.shape[1])
        from . import _kernels      # lazy: numba (~0.4 s to import) only when energies are summed
        _kernels.total_energy(np.ascontiguousarray(su, dtype=np.float64),
                              np.ascontiguousarray(sv, dtype=np.float64), m, beta, off, fext, e_static, out)
        return out

    def energy_error(self):
        """The energy ledger's error: ``max |E(t) + W(t) - E(0)| / E(0)`` over the samples.

        ``E`` is :meth:`total_energy`, ``W`` :meth:`dissipated_energy` (zero for a lossless run). Dimensionless;
        nan when E(0) = 0.
        """
        if self._energy_error is None:
            e = self.total_energy()
            if self.dissipative:
                e = e + self.dissipated_energy()
            e0 = e[0]
            self._energy_error = float(np.max(np.abs(e - e0)) / e0) if e0 > 0 else float("nan")
        return self._energy_error

    # ------------------------------------------------------------------ rescaling
    def rescale(self, v0):
        """The exact Hertz-rescaled result for another impact velocity (no damping).

        Hertz chains are self-similar: with ``s = v0_new / v0``,
        ``t -> t s^(-1/5)``, ``u -> u s^(4/5)``, ``v -> v s`` (so ``F -> F s^(6/5)``).

        Parameters
        ----------
        v0 : float, m/s
            New striker velocity (> 0).

        Returns
        -------
        Result
            A new result; its ``dt`` and ``sample_rate`` are rescaled too.

        Raises
        ------
        ValueError
            If the result is damped, has no striker, or has initial gaps or precompression (which
            set a length scale and break the self-similarity), or ``v0`` is not > 0.
        """
        if self.dissipative:
            raise ValueError("rescale refuses a damped (dissipative) result: a dissipative law breaks the Hertz "
                             "self-similarity (a dashpot scales like v0, not v0^(6/5)); simulate each impact "
                             "velocity instead")
        if self.striker is None:
            raise ValueError("rescale needs a striker result (striker=None has no impact velocity)")
        if self.precompression or (self.initial_gap is not None and np.any(self.initial_gap != 0)):
            raise ValueError("rescale refuses results with initial_gap or precompression (not self-similar)")
        v1 = _finite(v0, "v0", "m/s")
        if v1 <= 0:
            raise ValueError(f"v0={v0!r} m/s; need > 0")
        f = hertz_factors(v1, self.striker.velocity)
        ts, us, s = f.t, f.u, f.v
        out = Result(self.t * ts, self.u * us, self.v * s, self.striker_u * us, self.striker_v * s,
                     self.chain, replace(self.striker, velocity=v1), dt=self.dt * ts, method=self.method,
                     sample_rate=self.sample_rate / ts, damping=None, initial_gap=self.initial_gap,
                     precompression=None)
        out._energy_error = self._energy_error
        return out

    # ------------------------------------------------------------------ I/O
    def save(self, path):
        """Write the HDF5 layout of DESIGN.md atomically (temp file in the same folder, then replace).

        Layout: ``/t``; ``/u``, ``/v`` (n_beads, n_t); ``/chain/radii``, ``/chain/masses``,
        ``/chain/beta`` (contact order); ``/striker/u``, ``/striker/v`` with attributes ``mass``,
        ``radius``, ``beta``, ``velocity``; root attributes ``dt``, ``method``, ``sample_rate``,
        ``material`` (E, nu, rho), ``wall_left``, ``wall_right``, ``damping`` (0.0 when off; a
        scalar or one value per contact, N s/m), ``energy_error``, ``format_version``,
        ``ldvkit_version``. Extras: root ``has_striker``, ``precompression`` (N, 0 when none),
        ``chain_name``; ``/chain/initial_gap`` (contact order, m) when gaps were given; for a dissipative run
        ``/dissipation/work`` (n_t, J: :meth:`dissipated_energy`) and, with a law, ``/dissipation``
        attributes ``law`` ("" for drag only) and one per coefficient (``c``, ``A``, ``alpha``, ``gamma``,
        ``p``, ``eps``, ``drag_tau``, in the units of :data:`sim.LAWS`).
        Without a striker there is no ``/striker`` group and ``has_striker`` is False.

        Parameters
        ----------
        path : str or os.PathLike
        """
        import h5py  # lazy: h5py (~0.2 s) only to save; `import sim` loads no heavy module

        path = os.fspath(path)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(suffix=".h5.tmp", dir=folder)
        os.close(fd)
        try:
            with h5py.File(tmp, "w") as f:
                f.create_dataset("t", data=self.t)
                f.create_dataset("u", data=self.u)
                f.create_dataset("v", data=self.v)
                g = f.create_group("chain")
                g.create_dataset("radii", data=self.chain.radii)
                g.create_dataset("masses", data=self.chain.masses)
                g.create_dataset("beta", data=self.chain.contact_beta(self.striker))
                if self.initial_gap is not None:
                    g.create_dataset("initial_gap", data=self.initial_gap)
                if self.striker is not None:
                    s = f.create_group("striker")
                    s.create_dataset("u", data=self.striker_u)
                    s.create_dataset("v", data=self.striker_v)
                    s.attrs["mass"] = self.striker.mass
                    s.attrs["radius"] = self.striker.radius
                    s.attrs["beta"] = self.chain.contact_beta(self.striker)[int(self.chain.wall_left)]
                    s.attrs["velocity"] = self.striker.velocity
                if self._dissipated is not None:
                    dg = f.create_group("dissipation")
                    dg.create_dataset("work", data=self._dissipated)
                    if self.dissipation is not None:
                        dg.attrs["law"] = self.dissipation.law or ""
                        for key, val in self.dissipation.parameters.items():
                            dg.attrs[key] = val
                a = f.attrs
                a["dt"] = self.dt
                a["method"] = self.method
                a["sample_rate"] = self.sample_rate
                mat = self.chain.material
                a["material"] = np.array([mat.E, mat.nu, mat.rho])
                a["wall_left"] = self.chain.wall_left
                a["wall_right"] = self.chain.wall_right
                a["damping"] = 0.0 if self.damping is None else np.asarray(self.damping, dtype=float)
                a["energy_error"] = self.energy_error()
                a["format_version"] = FORMAT_VERSION
                a["ldvkit_version"] = _ldvkit_version()
                a["has_striker"] = self.striker is not None
                a["precompression"] = 0.0 if not self.precompression else self.precompression
                a["chain_name"] = "" if self.chain.name is None else str(self.chain.name)
            mask = os.umask(0o022)      # mkstemp files are private (0600): publish with umask permissions
            os.umask(mask)
            os.chmod(tmp, 0o666 & ~mask)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.remove(tmp)
            raise

    def __repr__(self):
        return (f"Result({self.chain!r}, v0={self.v0}, method={self.method!r}, dt={self.dt:g} s, "
                f"n_t={self.n_t}, sample_rate={self.sample_rate:g} Hz)")


def load_result(path):
    """Read a :meth:`Result.save` file back into a :class:`Result`.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    Result
        On which ``total_energy()``, ``forces()`` and ``rescale()`` work.

    Raises
    ------
    ValueError
        If the file's ``format_version`` is newer than this reader's.
    """
    import h5py  # lazy: h5py (~0.2 s) only to load a saved Result

    with h5py.File(os.fspath(path), "r") as f:
        a = f.attrs
        ver = int(a.get("format_version", 1))
        if ver > FORMAT_VERSION:
            raise ValueError(f"{path}: format_version {ver} is newer than supported ({FORMAT_VERSION})")
        E, nu, rho = (float(x) for x in a["material"])
        name = str(a.get("chain_name", "")) or None
        chain = Chain(f["chain/radii"][()], Material(E, nu, rho), wall_left=bool(a["wall_left"]),
                      wall_right=bool(a["wall_right"]), masses=f["chain/masses"][()], name=name)
        has = bool(a.get("has_striker", "striker" in f))
        striker = su = sv = None
        if has:
            s = f["striker"]
            striker = Striker(velocity=float(s.attrs["velocity"]), radius=float(s.attrs["radius"]),
                              mass=float(s.attrs["mass"]), material=chain.material)
            su = s["u"][()]
            sv = s["v"][()]
        damp = np.asarray(a["damping"], dtype=float)
        damping = None if not np.any(damp) else (float(damp) if damp.ndim == 0 else damp)
        gap = f["chain/initial_gap"][()] if "initial_gap" in f["chain"] else None
        pre = float(a.get("precompression", 0.0)) or None
        dissipation = work = None
        if "dissipation" in f:
            dg = f["dissipation"]
            work = dg["work"][()] if "work" in dg else None
            if "law" in dg.attrs:
                law = str(dg.attrs["law"]) or None
                if law is not None and law not in LAWS:
                    raise ValueError(f"{path}: /dissipation law {law!r} is not one this reader knows "
                                     f"({', '.join(LAWS)})")
                kw = {key: float(dg.attrs[key]) for key in dg.attrs if key != "law"}
                dissipation = Dissipation(law, **kw)
        res = Result(f["t"][()], f["u"][()], f["v"][()], su, sv, chain, striker, dt=float(a["dt"]),
                     method=str(a["method"]), sample_rate=float(a["sample_rate"]), damping=damping,
                     initial_gap=gap, precompression=pre, dissipation=dissipation, dissipated=work)
        res._energy_error = float(a["energy_error"])
    return res
