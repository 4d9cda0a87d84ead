"""One type for everything the analysis has to say about its input.

A :class:`Diagnostic` names where it applies (file, channel, pass, time
span), how much it matters (severity) and what it is, in words. Every stage's
warnings become diagnostics where the chain runs it
(:mod:`pipeline.chain.runner`); the summary's ``warnings``, the text log of
the Rerun recording and the report all read the same records
(:attr:`pipeline.results.file.FileResult.diagnostics`).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Severities, least to most: a fact worth knowing, a caution on the numbers,
#: a stage or an input that failed.
SEVERITIES = ("INFO", "WARN", "ERROR")


@dataclass(frozen=True)
class Diagnostic:
    """A warning or status line about one input.

    Attributes
    ----------
    text : str
        In full, as the summary prints it; its first line is the headline
        that the text log and the terminal show.
    file : str
        The input's name (its recording's source).
    channel : str
        The channel it concerns ('' when not one channel).
    pass_no : int or None
        The pass it concerns (the window's index; None when file-wide).
    t_start_s, t_end_s : float or None
        The time span (s from the recording's time zero; None when file-wide).
    severity : str
        One of ``SEVERITIES``.

    Examples
    --------
    >>> d = Diagnostic("drum_accel: 3 samples clipped\\nat the rail", file="a.mcap",
    ...                channel="drum_accel", t_start_s=2.0)
    >>> d.headline
    'drum_accel: 3 samples clipped'
    >>> d.log_time_s
    2.0
    """

    text: str
    file: str = ""
    channel: str = ""
    pass_no: int | None = None
    t_start_s: float | None = None
    t_end_s: float | None = None
    severity: str = "WARN"

    def __post_init__(self) -> None:
        if self.severity not in SEVERITIES:
            raise ValueError(f"severity {self.severity!r} is not one of {SEVERITIES}")

    @property
    def headline(self) -> str:
        """The first line of the text."""
        return self.text.splitlines()[0] if self.text else ""

    @property
    def log_time_s(self) -> float:
        """Where a time line shows it (s): its start, or the recording's start."""
        return 0.0 if self.t_start_s is None else float(self.t_start_s)


def of_data_issue(issue) -> Diagnostic:
    """A reader's :class:`~pipeline.recording.DataIssue` as a diagnostic."""
    return Diagnostic(str(issue), file=issue.file, channel=issue.channel or "",
                      t_start_s=issue.t_s)
