"""The least-squares problem of the ``k1`` fit: measured and simulated drum
envelopes over the sweep segments, the parameters and their priors.

Parameters, in this order (``names``):

- ``log_k1``, ``log_c1``: soil stiffness and damping;
- ``log_scale`` (when its prior is not zero): the drum amplitude's scale
  against the machine file. Scaling ``M``, ``K``, ``C`` and ``m0r`` together
  leaves every acceleration unchanged, so the drum's data fix only
  ``gain m0r / m1``, ``k1 / m1`` and ``c1 / m1``; with ``m1`` from the machine
  file the scale carries the accelerometer's gain and ``m0r``, under the prior
  their tolerances give. A miscalibrated sensor then moves the scale, not ``k1``;
- ``lag`` (when its prior is not zero): a correction of the excitation's time
  base, under the tracker's lag uncertainty.

Residuals are the measured minus the simulated envelope magnitudes of the
active segments, over a common weight (the noise level), followed by one row
per prior.

A declared sensor chain (the drum accelerometer's mount resonance, the
logger's low-pass: :mod:`pipeline.model.sensor_response`) filters the model's
drum acceleration before its envelope, rather than the measured envelope
being divided by the response at the instantaneous frequency: the chain's
group delay (4 ms for a 4th-order 100 Hz low-pass) shifts the envelope of a
one-second resonance crossing, which a per-frame division would leave in, and
filtering keeps the fit's rule that model and measurement pass the same
operators. Undeclared, nothing is filtered.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from pipeline.model import Machine, drum_dynamic_stiffness, omega_n3
from pipeline.model.drum_filter import DriveForce, drum_poles
from pipeline.model.sensor_response import drum_sample_filter

from .drum_model import DriveBasis, drive_basis, lagged_force, simulate_drum_accel
from .envelope import FrameEnvelope, edge_s

#: Simulation lead before each segment (s), started from the steady state:
#: several time constants of the drum-soil mode even at 5 % damping.
LEAD_S = 1.5
#: Spacing of the fitted envelope samples (s); the interval accounts for their
#: correlation.
FRAME_S = 0.02
#: Bounds of the amplitude scale: a factor 20 either way still finds data in
#: the wrong unit (g against m/s^2 is 9.81), which the pass then names.
SCALE_BOUNDS = (0.05, 20.0)


@dataclass(frozen=True)
class Segment:
    """One sweep segment: simulation span ``[i0, i1)`` in samples and the
    fitted samples ``idx`` (indices into the span)."""

    i0: int
    i1: int
    idx: np.ndarray
    name: str = ""


def sweep_segments(t_s, valid, omega, segments, omega_min, rate_hz, sigma_s,
                   names=None) -> list[Segment]:
    """The fitted samples of each sweep segment: every ``FRAME_S``, valid, at
    ``omega >= omega_min``, clear of the span's edges where the kernel is cut."""
    n = t_s.size
    edge = int(np.ceil(edge_s(sigma_s) * rate_hz))
    step = max(1, int(round(FRAME_S * rate_hz)))
    lead = int(round(LEAD_S * rate_hz))
    out = []
    names = list(names) if names is not None else [""] * len(segments)
    for (t0, t1), name in zip(segments, names, strict=True):
        j0, j1 = int(np.searchsorted(t_s, t0)), int(np.searchsorted(t_s, t1))
        i0, i1 = max(0, j0 - lead), min(n, j1 + edge)
        cand = np.arange(j0, j1, step)
        cand = cand[(cand >= i0 + edge) & (cand < i1 - edge)]
        cand = cand[(omega[cand] >= omega_min) & valid[cand]]
        if cand.size >= 8:
            out.append(Segment(i0, i1, cand - i0, name))
    return out


class EnvelopeProblem:
    """Measured envelopes, the drive and the model of one pass's sweeps.

    Parameters
    ----------
    machine : Machine
    meas, valid, theta, omega, domega : ndarray (n,)
        Drum samples (m/s^2, 0 where invalid), their validity, and the tracked
        excitation at the samples (rad, rad/s, rad/s^2).
    segs : list of Segment
    rate_hz, sigma_s : float
        Sample rate (Hz) and the envelope low-pass width (s).
    scale_std, lag_std_s : float
        Prior 1-sigma of ``log_scale`` and of the time-base correction (s);
        0 fixes the parameter (scale 1, no correction).
    force_factors : dict, optional
        Per segment name, the eccentric moment in force over the machine
        file's (an amplitude setting changed inside the pass); 1 for the rest.
        The drum's response is linear in ``m0r``, so it scales the segment's
        simulated envelope.
    """

    def __init__(self, machine: Machine, meas, valid, theta, omega, domega,
                 segs: list[Segment], rate_hz: float, sigma_s: float,
                 scale_std: float, lag_std_s: float,
                 force_factors: dict[str, float] | None = None) -> None:
        self.machine = machine
        self.force_factors = [float((force_factors or {}).get(s.name, 1.0)) for s in segs]
        self.meas, self.valid = meas, valid
        self.segs = segs
        self.dt = 1.0 / rate_hz
        self.sigma_s = sigma_s
        self.scale_std, self.lag_std_s = float(scale_std), float(lag_std_s)
        self.names = ["log_k1", "log_c1"] + (["log_scale"] if self.scale_std > 0 else []) \
            + (["lag"] if self.lag_std_s > 0 else [])
        self.env = [FrameEnvelope(valid[s.i0:s.i1], rate_hz, theta[s.i0:s.i1], s.idx, sigma_s)
                    for s in segs]
        self.z_meas = [e.magnitude(meas[s.i0:s.i1]) for e, s in zip(self.env, segs,
                                                                    strict=True)]
        self.drive = [(theta[s.i0:s.i1], omega[s.i0:s.i1], domega[s.i0:s.i1]) for s in segs]
        self.omega = omega
        # the sensor chain is the sensors', not the machine file's: a
        # perturbed file (tolerance sensitivities) keeps it
        self.sensor = drum_sample_filter(machine, rate_hz)
        self.weight = 1.0
        self.active = list(range(len(segs)))
        self._pole_cache: dict[tuple, object] = {}
        self._force: dict[tuple[int, float], DriveForce] = {}
        self._basis: dict[int, DriveBasis] = {}
        self._env_cache: dict[tuple, np.ndarray] = {}
        #: the damping law's exponent (:mod:`.damping_law`); 0: viscous
        self.law_n = 0.0
        self._dyn: dict[tuple, tuple] = {}

    # -- parameters ------------------------------------------------------------
    @property
    def npar(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int | None:
        return self.names.index(name) if name in self.names else None

    def scale(self, p) -> float:
        i = self.index("log_scale")
        return 1.0 if i is None else float(np.exp(p[i]))

    def lag(self, p) -> float:
        i = self.index("lag")
        return 0.0 if i is None else float(p[i])

    def point(self, k1: float, zeta: float, scale: float = 1.0, lag: float = 0.0) -> np.ndarray:
        c1 = 2.0 * zeta * np.sqrt(k1 * self.machine.m1_kg)
        vals = {"log_k1": np.log(k1), "log_c1": np.log(c1), "log_scale": np.log(scale),
                "lag": lag}
        return np.array([vals[n] for n in self.names], float)

    def bounds(self, k1_bounds) -> tuple[list[float], list[float], list[float]]:
        """Lower and upper bounds and the solver's ``x_scale`` per parameter."""
        table = {"log_k1": (np.log(k1_bounds[0]), np.log(k1_bounds[1]), 0.01),
                 "log_c1": (0.0, np.log(1e8), 0.1),
                 "log_scale": (np.log(SCALE_BOUNDS[0]), np.log(SCALE_BOUNDS[1]), 0.01),
                 "lag": (-0.2, 0.2, 1e-3)}
        lo, hi, xs = zip(*(table[n] for n in self.names), strict=True)
        return list(lo), list(hi), list(xs)

    # -- the model ---------------------------------------------------------------
    def _poles(self, machine: Machine, k1: float, c1: float):
        # keyed by the machine too: a tolerance sensitivity simulates every
        # segment with the same perturbed file
        key = (k1, c1) if machine is self.machine else (machine, k1, c1)
        if key not in self._pole_cache:
            if len(self._pole_cache) > 64:
                self._pole_cache.clear()
            self._pole_cache[key] = drum_poles(machine, k1, c1)
        return self._pole_cache[key]

    def unscaled(self, p, j: int, machine: Machine | None = None,
                 bump: np.ndarray | None = None) -> np.ndarray:
        """Simulated envelope magnitude of segment ``j`` at scale 1 (m/s^2).

        ``machine`` replaces the machine file's (for tolerance sensitivities);
        ``bump`` adds a relative frequency error ``bump(t)`` to the drive.
        """
        k1, c1 = float(np.exp(p[0])), float(np.exp(p[1]))
        tau = self.lag(p)
        plain = machine is None and bump is None
        key = (j, k1, c1, tau, self.law_n)
        if plain and key in self._env_cache:
            return self._env_cache[key]
        m = self.machine if machine is None else machine
        th, w, dw = self.drive[j]
        if tau:
            th, w = th + w * tau + 0.5 * dw * tau**2, w + dw * tau
        force = None
        if bump is not None:
            dt = self.dt
            dw = dw * (1.0 + bump) + w * np.gradient(bump, dt)
            th = th + np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] * bump[1:]
                                                              + w[:-1] * bump[:-1]) * dt)])
            w = w * (1.0 + bump)
        elif machine is None or machine.m0r_kgm == self.machine.m0r_kgm:
            # the force is the unbalance's alone (m0r and the drive): a machine
            # file perturbed in any other value shares it
            force = self._lagged_force(j, tau)
        acc = simulate_drum_accel(m, k1, c1, th, w, dw, self.dt, self._poles(m, k1, c1), force)
        z = self.env[j].magnitude(self.as_measured(acc))
        if self.force_factors[j] != 1.0:
            z = z * self.force_factors[j]
        if self.law_n:
            z = z * self._law_ratio(m, j, k1, c1)
        if plain:
            if len(self._env_cache) > 32:
                self._env_cache.clear()
            self._env_cache[key] = z
        return z

    def _lagged_force(self, j: int, tau: float) -> DriveForce:
        """Segment ``j``'s drum force under the time-base correction ``tau``
        (s), from the segment's :func:`drive_basis` (built once per drive)."""
        fkey = (j, tau)
        if fkey not in self._force:
            if j not in self._basis:
                self._basis[j] = drive_basis(*self.drive[j], self.dt)
            if len(self._force) > 16:
                self._force.clear()
            self._force[fkey] = lagged_force(self.machine, self._basis[j], tau)
        return self._force[fkey]

    def _law_ratio(self, machine: Machine, j: int, k1: float, c1: float) -> np.ndarray:
        """The law's steady drum receptance over the viscous one at segment
        ``j``'s frames (``c1`` the viscous damping at ``omega_n3``)."""
        key = (machine, j)
        if key not in self._dyn:
            if len(self._dyn) > 32:
                self._dyn.clear()
            w = np.maximum(self.omega[self.segs[j].i0 + self.segs[j].idx], 1.0)
            self._dyn[key] = (w, drum_dynamic_stiffness(machine, w))
        w, d = self._dyn[key]
        c_law = c1 * (w / omega_n3(machine, k1)) ** -self.law_n
        return np.abs(k1 + 1j * w * c1 + d) / np.abs(k1 + 1j * w * c_law + d)

    def as_measured(self, accel_mps2: np.ndarray) -> np.ndarray:
        """The model's drum acceleration as the declared sensor chain reads it."""
        return accel_mps2 if self.sensor is None else self.sensor(accel_mps2)

    def data_residuals(self, p, segments=None) -> np.ndarray:
        """Measured minus simulated envelopes of the active (or given) segments,
        over the weight."""
        s = self.scale(p)
        js = self.active if segments is None else segments
        return np.concatenate([(self.z_meas[j] - s * self.unscaled(p, j)) / self.weight
                               for j in js])

    def prior_residuals(self, p) -> np.ndarray:
        out = []
        i = self.index("log_scale")
        if i is not None:
            out.append(p[i] / self.scale_std)
        i = self.index("lag")
        if i is not None:
            out.append(p[i] / self.lag_std_s)
        return np.array(out, float)

    def residuals(self, p) -> np.ndarray:
        return np.concatenate([self.data_residuals(p), self.prior_residuals(p)])

    def n_data(self, segments=None) -> int:
        js = self.active if segments is None else segments
        return int(sum(self.segs[j].idx.size for j in js))

    def grid_cost(self, k1: float, zeta: float) -> tuple[float, np.ndarray]:
        """Data cost at ``(k1, zeta)`` with the scale at its least-squares value
        (the grid has no noise level yet, so no prior), and that point."""
        p = self.point(k1, zeta)
        zs = [self.unscaled(p, j) for j in self.active]
        zm = [self.z_meas[j] for j in self.active]
        s = 1.0
        if self.index("log_scale") is not None:
            num = sum(float(np.dot(a, b)) for a, b in zip(zm, zs, strict=True))
            den = sum(float(np.dot(b, b)) for b in zs)
            s = float(np.clip(num / den, *SCALE_BOUNDS)) if den > 0 and num > 0 else 1.0
        cost = sum(float(np.sum((a - s * b) ** 2)) for a, b in zip(zm, zs, strict=True))
        return (cost if np.isfinite(cost) else np.inf), self.point(k1, zeta, s)

    def with_machine(self, **changes) -> Machine:
        """The machine file with some values replaced (for sensitivities)."""
        return dataclasses.replace(self.machine, **changes)
