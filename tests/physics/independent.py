"""A roller simulator that shares no numerical code with the fit.

The pipeline's fit simulates the drum through ``pipeline.model`` (matrices,
modal decomposition, first-order hold). A batch simulated by that same engine
can only show consistency: a shared error cancels. This module writes the
equations of motion out from the masses, stiffnesses and dampings, as forces
on each body, and integrates many passes at once by a classical fixed-step
Runge-Kutta scheme vectorized over the passes (checked against
``scipy.integrate.solve_ivp`` DOP853 in ``test_independent_sim.py``). It
imports nothing from ``pipeline.model``, ``pipeline.fit`` or
``pipeline.simulate``; only the data containers of ``pipeline.recording``
carry its output to the MCAP writer.

Bodies and forces (``x1`` drum heave, ``x`` chassis heave at C, ``phi`` pitch,
all up positive, measured from the static equilibrium):

- mount extension ``d2 = (x - a phi) - x1``, force ``f2 = k2 d2 + c2 d2'``
  pulls the drum up and the chassis point I2 down;
- tyre compression ``d3 = x + b phi``, force ``f3 = k3 d3 + c3 d3'`` pushes
  the chassis point I3 down;
- soil: bilateral ``fs = -k1 x1 - c1 x1'``, ``c1`` fixed by the mean
  stiffness (a viscous dashpot) unless the soil's damping law says otherwise
  (:func:`soil_damping`: a frequency-independent loss factor, ``c1 = eta
  k1(t) / omega(t)``, or a damping ratio held as ``k1`` varies, ``c1 = 2 zeta
  sqrt(k1(t) m1)``); unilateral, the total contact
  force ``W + fs`` cannot pull, so ``fs = max(-k1 x1 - c1 x1', -W)`` with ``W``
  the static drum load;
- soil with a force-dependent stiffness (a drum whose contact width grows
  with the load, :func:`line_contact_force`): the total contact force is
  ``Fc(delta) = W (delta / delta0)^(1 / (1 - p))`` of the penetration
  ``delta = delta0 - x1`` below the unloaded surface, ``delta0 = W / ((1 - p) k1)``,
  so its tangent stiffness is ``k1 (Fc / W)^p`` (``k1`` at the static load);
  ``fs = max(Fc - W - c1 x1', -W)``, unilateral always;
- ``m1 x1'' = F(t) + f2 + fs``;
  ``m2 x'' + m23 phi'' = -f2 - f3``; ``m23 x'' + m3 phi'' = a f2 - b f3``;
- ``F = m0r (omega^2 sin theta - omega' cos theta)``, the drive in closed form
  (raised-cosine ramps, ``theta`` their exact integral); where the amplitude
  setting changes inside a pass, ``m0r(t) = m0r g(t)`` and the force is the
  eccentric's whole inertial force ``-d^2/dt^2 (m0r g sin theta)``:
  ``m0r (g (omega^2 sin theta - omega' cos theta) - 2 g' omega cos theta
  - g'' sin theta)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

G = 9.80665


@dataclass(frozen=True)
class TrueRoller:
    """The machine as it really is (it may differ from its machine file)."""

    m1: float
    m2: float
    m3: float
    m23: float
    k2: float
    k3: float
    a: float
    b: float
    m0r: float
    c2: float
    c3: float

    @classmethod
    def of(cls, machine, **factors: float) -> TrueRoller:
        """From a machine file's values, each multiplied by ``factors[name]``."""
        vals = dict(m1=machine.m1_kg, m2=machine.m2_kg, m3=machine.m3_kgm2,
                    m23=machine.m23_kgm, k2=machine.k2_n_per_m, k3=machine.k3_n_per_m,
                    a=machine.a_m, b=machine.b_m, m0r=machine.m0r_kgm,
                    c2=machine.c2_ns_per_m, c3=machine.c3_ns_per_m)
        for k, f in factors.items():
            vals[k] *= f
        return cls(**vals)

    @property
    def static_drum_load_n(self) -> float:
        # the chassis (m2 less the traction group m23/b) sits at C; the mount
        # carries its share b/(a+b), the traction group stands on the tyres
        chassis = self.m2 - self.m23 / self.b
        return G * (self.m1 + chassis * self.b / (self.a + self.b))

    def omega_n3(self, k1: float) -> float:
        """Highest undamped natural frequency (rad/s), from the written-out system."""
        m1, m2, m3, m23, k2, k3, a, b = (self.m1, self.m2, self.m3, self.m23, self.k2,
                                         self.k3, self.a, self.b)
        M = np.array([[m1, 0, 0], [0, m2, m23], [0, m23, m3]], float)
        K = np.array([[k1 + k2, -k2, a * k2],
                      [-k2, k2 + k3, -a * k2 + b * k3],
                      [a * k2, -a * k2 + b * k3, a * a * k2 + b * b * k3]], float)
        w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
        return float(np.sqrt(np.max(w2)))


@dataclass(frozen=True)
class PassDrive:
    """Idle, raised-cosine run-up, steady, raised-cosine run-down, idle."""

    omega_op: float
    t_up: float
    t_steady: float
    t_down: float
    t_idle: float = 2.0
    #: the amplitude setting changed inside the pass: the eccentric moment goes
    #: from the roller's ``m0r`` to ``m0r_ratio`` times it by a raised cosine of
    #: ``m0r_switch_s`` starting at ``m0r_switch_t_s`` (s, pass time); NaN: none
    m0r_switch_t_s: float = math.nan
    m0r_ratio: float = 1.0
    m0r_switch_s: float = 0.3

    @property
    def edges(self) -> tuple[float, float, float, float]:
        t1 = self.t_idle
        return t1, t1 + self.t_up, t1 + self.t_up + self.t_steady, \
            t1 + self.t_up + self.t_steady + self.t_down

    @property
    def duration_s(self) -> float:
        return self.edges[3] + self.t_idle


def drive_arrays(d: list[PassDrive], t: np.ndarray):
    """``omega``, ``omega'``, ``theta`` of each pass at times ``t`` (B, n), closed form."""
    t = np.asarray(t, float)[None, :]
    col = lambda f: np.array([f(p) for p in d], float)[:, None]  # noqa: E731
    t1, t2 = col(lambda p: p.edges[0]), col(lambda p: p.edges[1])
    t3, t4 = col(lambda p: p.edges[2]), col(lambda p: p.edges[3])
    w_op, tu, td = col(lambda p: p.omega_op), col(lambda p: p.t_up), col(lambda p: p.t_down)
    su = np.clip((t - t1) / tu, 0.0, 1.0)
    sd = np.clip((t - t3) / td, 0.0, 1.0)
    up, st, dn = (t >= t1) & (t < t2), (t >= t2) & (t < t3), (t >= t3) & (t < t4)
    w = np.where(up, 0.5 * w_op * (1 - np.cos(np.pi * su)), 0.0)
    w = np.where(st, w_op, w)
    w = np.where(dn, 0.5 * w_op * (1 + np.cos(np.pi * sd)), w)
    dw = np.where(up, 0.5 * w_op * np.pi / tu * np.sin(np.pi * su), 0.0)
    dw = np.where(dn, -0.5 * w_op * np.pi / td * np.sin(np.pi * sd), dw)
    th = (0.5 * w_op * tu * (su - np.sin(np.pi * su) / np.pi)
          + w_op * np.clip(t - t2, 0.0, t3 - t2)
          + 0.5 * w_op * td * (sd + np.sin(np.pi * sd) / np.pi))
    return w, dw, th


def m0r_profile(d: list[PassDrive], t: np.ndarray):
    """``g``, ``g'``, ``g''`` of each pass at times ``t`` (B, n): the eccentric
    moment over the roller's, 1 before a switch, ``m0r_ratio`` after it."""
    t = np.asarray(t, float)[None, :]
    col = lambda f: np.array([f(p) for p in d], float)[:, None]  # noqa: E731
    t0, dur = col(lambda p: p.m0r_switch_t_s), col(lambda p: p.m0r_switch_s)
    dr = col(lambda p: p.m0r_ratio - 1.0)
    # no switch: t0 NaN, and the comparisons below are all False
    inside = (t >= t0) & (t < t0 + dur)
    s = np.where(inside, (t - t0) / dur, np.where(t >= t0 + dur, 1.0, 0.0))
    g = 1.0 + dr * 0.5 * (1.0 - np.cos(np.pi * s))
    dg = np.where(inside, dr * 0.5 * np.pi / dur * np.sin(np.pi * s), 0.0)
    ddg = np.where(inside, dr * 0.5 * (np.pi / dur) ** 2 * np.cos(np.pi * s), 0.0)
    return g, dg, ddg


def eccentric_force(m0r: np.ndarray, d: list[PassDrive], t: np.ndarray) -> np.ndarray:
    """The eccentric's vertical force on the drum (N, (B, n)): minus the second
    derivative of its moment's height, ``-d^2/dt^2 (m0r g(t) sin theta)``."""
    w, dw, th = drive_arrays(d, t)
    g, dg, ddg = m0r_profile(d, t)
    sin, cos = np.sin(th), np.cos(th)
    # g = 1, g' = g'' = 0 without a switch: the same numbers as m0r times the
    # constant-moment force, to the bit
    return np.asarray(m0r, float)[:, None] * (g * (w * w * sin - dw * cos)
                                              - 2.0 * dg * w * cos - ddg * sin)


@dataclass(frozen=True)
class Soil:
    """``k1(t) = k1 (1 + gradient (s - 1/2)) (1 - depth exp(-(t - t_spot)^2 / (2 w^2)))``
    with ``s`` running 0 to 1 from the run-up's start to the run-down's end;
    times a box ``1 - box_depth`` between ``box_t0_s`` and ``box_t1_s`` (tanh
    edges of ``box_edge_s``; a step when it outlasts the pass) and a random
    field ``exp(field_sd g(t))``, ``g`` a unit Gaussian process with
    correlation time ``field_corr_s`` (64 random cosines, seeded)."""

    k1: float
    zeta: float
    gradient: float = 0.0
    spot_depth: float = 0.0
    spot_t_s: float = 0.0
    spot_width_s: float = 0.5
    unilateral: bool = False
    box_depth: float = 0.0
    box_t0_s: float = 0.0
    box_t1_s: float = 0.0
    box_edge_s: float = 0.05
    field_sd: float = 0.0
    field_corr_s: float = 1.0
    field_seed: int = 0
    #: force-dependent stiffness ``k(F) = k1 (F / W)^p`` of a line contact
    #: (module notes, :func:`line_contact_force`); 0: the linear soil
    contact_exponent: float = 0.0
    #: frequency-independent (hysteretic) damping: ``c1 = loss_factor k1(t) /
    #: omega(t)``, the excitation's frequency, floored at ``loss_omega_floor``
    #: of the operating speed (the drum hardly moves below it); 0: viscous
    loss_factor: float = 0.0
    loss_omega_floor: float = 0.2
    #: the damping ratio held as the stiffness varies along the lane:
    #: ``c1 = 2 zeta sqrt(k1(t) m1)``; False: ``c1`` of the mean stiffness
    zeta_follows_k1: bool = False

    def k1_at(self, t: np.ndarray, drive: PassDrive) -> np.ndarray:
        t = np.asarray(t, float)
        t1, _, _, t4 = drive.edges
        s = np.clip((t - t1) / (t4 - t1), 0.0, 1.0)
        k = self.k1 * (1.0 + self.gradient * (s - 0.5))
        if self.spot_depth:
            k = k * (1.0 - self.spot_depth * np.exp(-0.5 * ((t - self.spot_t_s)
                                                             / self.spot_width_s) ** 2))
        if self.box_depth:
            e = self.box_edge_s
            box = 0.5 * (np.tanh((t - self.box_t0_s) / e) - np.tanh((t - self.box_t1_s) / e))
            k = k * (1.0 - self.box_depth * box)
        if self.field_sd:
            rng = np.random.default_rng(self.field_seed)
            w = rng.standard_normal(64) / self.field_corr_s
            ph = rng.uniform(0.0, 2.0 * np.pi, 64)
            g = np.sqrt(2.0 / 64) * np.cos(np.multiply.outer(t, w) + ph).sum(axis=-1)
            k = k * np.exp(self.field_sd * g)
        return k

    def c1(self, m1: float) -> float:
        # damping fixed by the mean stiffness: a viscous dashpot of the soil
        return 2.0 * self.zeta * math.sqrt(self.k1 * m1)

    @property
    def damping_varies(self) -> bool:
        """Whether ``c1`` changes in time (:func:`soil_damping`)."""
        return bool(self.loss_factor) or self.zeta_follows_k1


def soil_damping(soil: Soil, m1: float, k1_t: np.ndarray, omega_t: np.ndarray,
                 omega_op: float) -> np.ndarray:
    """``c1`` (N s/m) at the times of ``k1_t`` (N/m) and ``omega_t`` (rad/s)
    under the soil's damping law: a loss factor (``eta k1 / omega``), a damping
    ratio held as ``k1`` varies (``2 zeta sqrt(k1 m1)``), else the viscous
    ``c1`` of the mean stiffness."""
    if soil.loss_factor:
        w = np.maximum(omega_t, soil.loss_omega_floor * omega_op)
        return soil.loss_factor * k1_t / w
    if soil.zeta_follows_k1:
        return 2.0 * soil.zeta * np.sqrt(k1_t * m1)
    return np.full(np.shape(k1_t), soil.c1(m1))


def _damping_all(rollers, soils, drives, k_all, tt):
    """``c1`` of every pass at the block's half steps (B, n), or None when every
    soil is viscous (the constant ``c1`` then stands, bit for bit)."""
    if not any(s.damping_varies for s in soils):
        return None
    w_all = drive_arrays(drives, tt)[0]
    return np.stack([soil_damping(s, r.m1, k, w, d.omega_op) for s, r, k, w, d
                     in zip(soils, rollers, k_all, w_all, drives, strict=True)])


@dataclass
class BatchResult:
    """Point accelerations (B, n, 3) at the output times, and contact figures."""

    t_s: np.ndarray
    accel_mps2: np.ndarray
    lifted_fraction_steady: np.ndarray
    lifted_fraction_sweep: np.ndarray
    extra: dict = field(default_factory=dict)


def line_contact_force(x1, v1, k1, c1, w_load, exponent):
    """Dynamic soil force (N) of a soil whose stiffness grows with the contact
    force, ``k(F) = k1 (F / W)^p``, unilateral.

    A cylinder on a half-space touches it along a strip whose width grows with
    the load (Hertz's line contact: ``b ~ sqrt(F)``), and the soil under a wider
    strip is stiffer; ``p = 1/3`` makes ``Fc ~ delta^(3/2)``, Hertz's law for a
    compliant body, ``p = 0`` the linear soil. ``x1`` up from the static
    equilibrium (m), ``v1`` its rate (m/s), ``k1`` the tangent stiffness at the
    static load ``W`` (N/m, N), ``c1`` the dashpot (N s/m).
    """
    ex = 1.0 / (1.0 - exponent)
    delta0 = w_load / ((1.0 - exponent) * k1)
    pen = np.maximum(1.0 - x1 / delta0, 0.0)  # penetration over the static one
    fc = w_load * pen ** ex
    return np.maximum(fc - w_load - c1 * v1, -w_load)


def _rhs(z, f_ecc, k1, c1, p):
    """``z' `` of the written-out equations, vectorized over passes (B, 6)."""
    x1, x, ph, v1, v, w = z.T
    d2 = x - p["a"] * ph - x1
    d2d = v - p["a"] * w - v1
    f2 = p["k2"] * d2 + p["c2"] * d2d
    d3 = x + p["b"] * ph
    f3 = p["k3"] * d3 + p["c3"] * (v + p["b"] * w)
    fs = -k1 * x1 - c1 * v1
    fs = np.where(p["uni"], np.maximum(fs, -p["W"]), fs)
    if "hertz" in p:  # only batches with such a soil: the others' numbers stay as they were
        fs = np.where(p["hertz"], line_contact_force(x1, v1, k1, c1, p["W"], p["pexp"]), fs)
    a1 = (f_ecc + f2 + fs) / p["m1"]
    r1, r2 = -f2 - f3, p["a"] * f2 - p["b"] * f3
    ax = p["i11"] * r1 + p["i12"] * r2
    aph = p["i12"] * r1 + p["i22"] * r2
    return np.stack([v1, v, w, a1, ax, aph], axis=1), fs


def simulate_batch(rollers: list[TrueRoller], soils: list[Soil], drives: list[PassDrive],
                   rate_hz: float = 1000.0, substeps: int = 4) -> BatchResult:
    """Integrate B passes at once; accelerations at ``rate_hz`` from rest.

    Classical RK4 with ``substeps`` steps per output sample (at 1 kHz and
    300 rad/s, ``omega h = 0.075``: amplitude error about ``(omega h)^4 / 120``,
    3e-7). The passes are padded to the longest with idle.
    """
    B = len(rollers)
    dur = max(d.duration_s for d in drives)
    n_out = int(round(dur * rate_hz))
    h = 1.0 / (rate_hz * substeps)
    arr = lambda f: np.array([f(i) for i in range(B)], float)  # noqa: E731
    p = {k: arr(lambda i, k=k: getattr(rollers[i], k)) for k in
         ("m1", "m2", "m3", "m23", "k2", "k3", "a", "b", "m0r", "c2", "c3")}
    det = p["m2"] * p["m3"] - p["m23"] ** 2
    p.update(i11=p["m3"] / det, i12=-p["m23"] / det, i22=p["m2"] / det,
             W=arr(lambda i: rollers[i].static_drum_load_n),
             uni=np.array([s.unilateral for s in soils]))
    pexp = arr(lambda i: soils[i].contact_exponent)
    if np.any(pexp != 0.0):
        p.update(hertz=pexp != 0.0, pexp=pexp)
    c1 = arr(lambda i: soils[i].c1(rollers[i].m1))
    z = np.zeros((B, 6))
    soil_force = np.zeros((B, n_out))
    out = np.zeros((B, n_out, 3))
    lifted = np.zeros((B, n_out), bool)
    block = 500  # output samples per block of precomputed drive
    for j0 in range(0, n_out, block):
        j1 = min(n_out, j0 + block)
        # drive and soil at every half step of the block
        tt = (j0 * substeps + np.arange(0, 2 * (j1 - j0) * substeps + 1) * 0.5) * h
        f_all = eccentric_force(p["m0r"], drives, tt)
        k_all = np.stack([soils[i].k1_at(tt, drives[i]) for i in range(B)])
        c_all = _damping_all(rollers, soils, drives, k_all, tt)
        cc = (lambda i: c1) if c_all is None else (lambda i, c=c_all: c[:, i])  # noqa: E731
        for j in range(j1 - j0):
            # the output sample at the start of the step
            dz, fs = _rhs(z, f_all[:, 2 * j * substeps], k_all[:, 2 * j * substeps],
                          cc(2 * j * substeps), p)
            out[:, j0 + j, 0] = dz[:, 3]
            out[:, j0 + j, 1] = dz[:, 4] - p["a"] * dz[:, 5]
            out[:, j0 + j, 2] = dz[:, 4] + p["b"] * dz[:, 5]
            lifted[:, j0 + j] = (p["uni"] | p.get("hertz", False)) & (fs <= -p["W"])
            soil_force[:, j0 + j] = fs
            for s in range(substeps):
                i = 2 * (j * substeps + s)
                k1a, k1b, k1c = k_all[:, i], k_all[:, i + 1], k_all[:, i + 2]
                fa, fb, fc = f_all[:, i], f_all[:, i + 1], f_all[:, i + 2]
                ca, cb, cc2 = cc(i), cc(i + 1), cc(i + 2)
                s1, _ = _rhs(z, fa, k1a, ca, p)
                s2, _ = _rhs(z + 0.5 * h * s1, fb, k1b, cb, p)
                s3, _ = _rhs(z + 0.5 * h * s2, fb, k1b, cb, p)
                s4, _ = _rhs(z + h * s3, fc, k1c, cc2, p)
                z = z + (h / 6.0) * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
    t = np.arange(n_out) / rate_hz
    steady = np.stack([(t >= d.edges[1]) & (t < d.edges[2]) for d in drives])
    sweep = np.stack([((t >= d.edges[0]) & (t < d.edges[1])) | ((t >= d.edges[2])
                                                                 & (t < d.edges[3]))
                      for d in drives])
    frac = lambda m: np.array([lifted[i][m[i]].mean() if m[i].any() else 0.0  # noqa: E731
                               for i in range(B)])
    return BatchResult(t, out, frac(steady), frac(sweep),
                       extra=_soil_force_figures(soil_force, steady, p["W"],
                                                 drive_arrays(drives, t)[2]))


def _soil_force_figures(soil_force, steady, w_load, theta) -> dict:
    """Per pass, over steady operation: the dynamic soil force's order-1
    amplitude (N, demodulated at the eccentric's angle) and the peak total
    contact force (N)."""
    amp, peak = [], []
    for fs, m, w, th in zip(soil_force, steady, w_load, theta, strict=True):
        if not m.any():
            amp.append(0.0)
            peak.append(float(w))
            continue
        amp.append(float(2.0 * abs(np.mean(fs[m] * np.exp(-1j * th[m])))))
        peak.append(float(w + fs[m].max()))
    return {"soil_force_amplitude_n": np.array(amp), "contact_force_peak_n": np.array(peak)}


def crossing_times(roller: TrueRoller, soil: Soil, drive: PassDrive) -> tuple[float, float]:
    """When the run-up and the run-down pass ``omega_n3`` of the local soil (s)."""
    t = np.arange(0.0, drive.duration_s, 1e-3)
    w = drive_arrays([drive], t)[0][0]
    k = soil.k1_at(t, drive)
    wn = np.array([roller.omega_n3(float(kk)) for kk in k[::50]])
    wn = np.interp(t, t[::50], wn)
    t1, t2, t3, t4 = drive.edges
    up = np.flatnonzero((t >= t1) & (t < t2) & (w >= wn))
    dn = np.flatnonzero((t >= t3) & (t < t4) & (w <= wn))
    return (float(t[up[0]]) if up.size else math.nan, float(t[dn[0]]) if dn.size else math.nan)
