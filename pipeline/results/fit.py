"""Results of the fit stage: one row of ``passes.csv`` per pass and more."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Contract column order of ``passes.csv`` (section 3).
CONTRACT_COLUMNS = (
    "source", "pass", "t_start_s", "t_end_s", "status", "k1_n_per_m",
    "k1_low_n_per_m", "k1_high_n_per_m", "c1_ns_per_m", "omega_n1_rad_s",
    "omega_n2_rad_s", "omega_n3_rad_s", "omega_op_rad_s", "a1_op_mm", "ax_op_mm",
    "aphi_op_rad", "isolation_pct", "message",
)
STATUSES = ("ok", "not_identifiable", "loss_of_contact", "model_misfit", "bad_data",
            "incomplete")


@dataclass(frozen=True)
class FittedCurve:
    """The fitted model's response curve for drawing beside the measured ones."""

    omega_rad_s: np.ndarray
    a1_m: np.ndarray
    ax_m: np.ndarray
    aphi_rad: np.ndarray


#: ``StiffnessTrack.flag`` values: a point to use, one the data barely
#: determine (its interval says how barely), and one without a value.
TRACK_FLAGS = ("good", "weak", "lifted", "invalid")


@dataclass(frozen=True)
class StiffnessTrack:
    """``k1`` along one pass, through its steady operation (``k1_track.*``).

    Attributes
    ----------
    t_s : ndarray (n,)
        Point times, seconds from the recording's time zero.
    k1_n_per_m, k1_low_n_per_m, k1_high_n_per_m : ndarray (n,)
        Soil stiffness and its 95 % interval (N/m); NaN where the point has
        no value (flag ``invalid`` or ``lifted``).
    c1_ns_per_m : ndarray (n,)
        Soil damping used or found at the point (N s/m).
    omega_rad_s : ndarray (n,)
        Excitation frequency at the point (rad/s).
    evidence : str
        ``amplitude`` (the drum's order-1 amplitude against the model, with
        ``c1`` and the scale from the pass's sweeps) or ``pulse`` (the drum's
        complex response relative to the force, whose phase the eccentric's
        phase pulse gives).
    flag : ndarray (n,) of str
        One of :data:`TRACK_FLAGS` per point.
    resolution_s : float
        Time over which one point averages the response (s).
    k1_rel_std_pass, k1_rel_std_shared : ndarray (n,) or None
        1-sigma of ``log k1`` per point: what differs from point to point
        (noise, tracking) and what the points share (sweep fit's ``c1`` and
        scale, machine file, the pulse's reference angle and delay).
    basis : str
        Where ``c1`` and the scale came from: ``sweep`` (the pass's own),
        ``file`` (the file's other passes), ``declared`` or ``prior``.
    k1_sensitivity : ndarray (n,) or None
        ``|d log k1 / d log X1|`` per point: how much a relative error of the
        drum's order-1 response moves the point's ``k1`` (its amplitude; with
        the pulse, amplitude and phase together).
    machine_shift : dict
        ``key -> ndarray (n,)``: ``d log k1`` of each point under one standard
        deviation of the machine-file key (with the sweep fit's shifts of
        ``c1`` and the scale); the squares sum to the machine's variance.
    k1_bracket_low, k1_bracket_high : ndarray (n,) or None
        Factors (<= 1, >= 1) the interval's ends carry beyond its 1-sigma:
        the soil's damping law and ``c1`` along the lane, which amplitudes
        cannot tell (:mod:`pipeline.fit.damping_law`); None: none.
    """

    t_s: np.ndarray
    k1_n_per_m: np.ndarray
    k1_low_n_per_m: np.ndarray
    k1_high_n_per_m: np.ndarray
    c1_ns_per_m: np.ndarray
    omega_rad_s: np.ndarray
    evidence: str
    flag: np.ndarray
    resolution_s: float
    k1_rel_std_pass: np.ndarray | None = None
    k1_rel_std_shared: np.ndarray | None = None
    basis: str = "sweep"
    k1_sensitivity: np.ndarray | None = None
    machine_shift: dict = field(default_factory=dict)
    k1_bracket_low: np.ndarray | None = None
    k1_bracket_high: np.ndarray | None = None


@dataclass(frozen=True)
class PassResult:
    """Everything known about one pass after the fit.

    ``row`` holds the contract's columns (``CONTRACT_COLUMNS``) plus extra
    columns (indicators, 1-DOF reading, advice, interval method) in order;
    values are floats (NaN when empty), ints or strings.
    """

    source: str
    pass_no: int
    status: str
    message: str
    row: dict[str, object]
    fitted_curve: FittedCurve | None = None
    warnings: tuple[str, ...] = field(default_factory=tuple)
    track: StiffnessTrack | None = None
    #: What a track still to be made needs (``pipeline.fit.track``'s
    #: ``TrackBasis`` of this pass's sweep fit, its ``TrackPoints`` while the
    #: file's other passes must supply the basis); None once used.
    track_basis: object | None = None
    track_points: object | None = None
    #: The machine the pass was analysed with: the machine file with the
    #: pass's amplitude setting and the vibrating mass (``pipeline.fit.amplitude``).
    machine: object | None = None


@dataclass(frozen=True)
class K1Fit:
    """The time-domain fit of one pass's drum response.

    Attributes
    ----------
    k1_n_per_m, c1_ns_per_m : float
        Fitted soil stiffness (N/m) and viscous soil damping (N s/m).
    k1_low_n_per_m, k1_high_n_per_m : float
        95 % interval of ``k1`` (N/m).
    k1_rel_std : float
        1-sigma relative uncertainty of ``k1`` behind the interval.
    lag_correction_s : float
        Fitted correction of the excitation's time base (s): the model is driven by
        the tracked excitation at ``t + lag_correction_s``.
    zeta1 : float
        Damping ratio of the drum-on-soil spring, ``c1 / (2 sqrt(k1 m1))``.
    n_frames_used : int
        Decimated baseband residuals in the fit.
    n_effective : float
        Effective number of independent residuals (autocorrelation-corrected).
    residual_rms_mps2 : float
        RMS of the envelope residual (m/s^2).
    converged : bool
        The optimizer reported success and the Jacobian has full rank.
    interval_method : str
        How the interval was built.
    segments : tuple of (float, float)
        The sweep segments used (s).
    omega_max_rad_s : float
        Highest excitation frequency inside the segments (rad/s).
    budget : dict
        1-sigma of ``log k1`` by source: ``noise``, ``tracking`` (tracker and
        time base), ``sensors`` (the amplitude scale's prior: drum gain, m0r),
        ``machine`` (the machine file's tolerances, ``m1`` among them), and
        ``pass`` (noise and tracking: what differs from pass to pass) and
        ``shared`` (sensors and machine: common to the passes of a file).
    scale, scale_rel_std : float
        Fitted drum amplitude scale against the machine file
        (``gain m0r / m1`` relative) and its 1-sigma (relative).
    gof_ratio, gof_limit : float
        Goodness of fit: residuals over what noise and tolerances explain, and
        the limit beyond which the model does not reproduce the pass.
    noise_rms_mps2 : float
        The envelope's noise level measured in the pass (m/s^2).
    ends : dict
        ``up`` / ``down`` -> (k1, low, high) of each sweep fitted alone, and
        ``z``, their disagreement in standard deviations (absent with one
        segment).
    c1_scale_cov : ndarray (2, 2) or None
        Covariance of ``(log c1, log scale)`` from the data and the priors.
    machine_shift : dict
        ``key -> (d log c1, d log scale)`` under one standard deviation of the
        machine-file key: how the fit's ``c1`` and scale move with it.
    k1_machine_shift : dict
        ``key -> d log k1`` under one standard deviation of the key.
    law_alt : dict
        The same sweeps refitted under a frequency-independent loss factor
        (:mod:`pipeline.fit.damping_law`): ``k1``, ``c1`` (at ``omega_n3``),
        ``scale``, and the two fits' ``cost`` and ``cost_viscous`` (half sums
        of squared weighted residuals) over ``n`` frames; {} when not refitted.
    """

    k1_n_per_m: float
    c1_ns_per_m: float
    k1_low_n_per_m: float
    k1_high_n_per_m: float
    k1_rel_std: float
    lag_correction_s: float
    zeta1: float
    n_frames_used: int
    n_effective: float
    residual_rms_mps2: float
    converged: bool
    interval_method: str
    segments: tuple[tuple[float, float], ...]
    omega_max_rad_s: float
    budget: dict = field(default_factory=dict)
    scale: float = 1.0
    scale_rel_std: float = 0.0
    gof_ratio: float = float("nan")
    gof_limit: float = float("nan")
    noise_rms_mps2: float = float("nan")
    ends: dict = field(default_factory=dict)
    c1_scale_cov: np.ndarray | None = None
    machine_shift: dict = field(default_factory=dict)
    k1_machine_shift: dict = field(default_factory=dict)
    law_alt: dict = field(default_factory=dict)


@dataclass(frozen=True)
class CompactionCurve:
    """``k1`` against pass number across the passes of one file.

    Attributes
    ----------
    pass_no : ndarray of int
        Passes with a fitted ``k1`` (status ``ok``), in order.
    k1_n_per_m, k1_low_n_per_m, k1_high_n_per_m : ndarray
        Fitted ``k1`` and its 95 % interval (N/m).
    gain_pct : ndarray
        Relative gain over the previous fitted pass (%), NaN for the first.
    gain_low_pct, gain_high_pct : ndarray
        Approximate 95 % interval of the gain (%).
    plateau : bool
        The last pass added less than ``threshold_pct`` within its uncertainty.
    threshold_pct : float
        The gain below which compaction is judged complete (%).
    message : str
        The plateau call in words.
    """

    pass_no: np.ndarray
    k1_n_per_m: np.ndarray
    k1_low_n_per_m: np.ndarray
    k1_high_n_per_m: np.ndarray
    gain_pct: np.ndarray
    gain_low_pct: np.ndarray
    gain_high_pct: np.ndarray
    plateau: bool
    threshold_pct: float
    message: str

    @property
    def advice(self) -> str:
        """The plateau call, for the report's operating advice."""
        return self.message


@dataclass(frozen=True)
class SweepEnvelopes:
    """Measured and simulated order-1 drum envelopes of one sweep, at the fit's
    parameters (:func:`pipeline.fit.compared_envelopes`).

    Attributes
    ----------
    direction : str
        ``run_up`` or ``run_down``.
    t_s, omega_rad_s : ndarray
        Frame times (s from the log's first sample) and excitation speed (rad/s).
    measured_a1_m : ndarray or None
        Measured drum envelope as displacement (m); None without a drum channel.
    simulated_a1_m : ndarray
        The model's drum envelope at the fitted ``k1``, ``c1`` (m).
    """

    direction: str
    t_s: np.ndarray
    omega_rad_s: np.ndarray
    measured_a1_m: np.ndarray | None
    simulated_a1_m: np.ndarray
