"""What the segmentation stage says of a pass window: how good its data are
(:func:`pipeline.segment.pass_quality`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ChannelQuality:
    """Flag counts of one channel inside a pass window.

    Fractions are of ``n_samples``; a sample may carry several flags, so the
    per-flag fractions may add up to more than ``invalid_frac``.
    """

    name: str
    n_samples: int
    nan_frac: float
    dropped_frac: float
    clipped_frac: float
    truncated_frac: float
    invalid_frac: float  # any flag
    longest_invalid_start_s: float | None  # start of the longest run of invalid samples
    longest_invalid_s: float  # its length (s)


@dataclass(frozen=True)
class PassQuality:
    """Data quality of one pass window.

    Attributes
    ----------
    pass_index : int
    channels : tuple of ChannelQuality
        One per accelerometer channel present in the recording.
    missing_channels : tuple of str
        Contract accelerometer channels absent from the recording.
    speed_coverage : float
        Fraction of the window within half a nominal pickup interval of a valid
        pickup sample (0 without a pickup).
    speed_longest_gap_s : float
        Longest stretch of the window without a valid pickup sample (s).
    bad_data : bool
        Too much of the drum channel missing, invalid or clipped to use the pass.
    reason : str
        Why ``bad_data``, naming the channel and the time; empty otherwise.
    reduced : bool
        A frame channel is missing or unusable: chassis motion is limited.
    drum_only : bool
        Both frame channels missing or unusable.
    notes : tuple of str
    warnings : tuple of str
        What bears on the pass's ``k1`` (clipped samples in the window), each
        naming the channel and the time.
    """

    pass_index: int
    channels: tuple[ChannelQuality, ...]
    missing_channels: tuple[str, ...]
    speed_coverage: float
    speed_longest_gap_s: float
    bad_data: bool
    reason: str
    reduced: bool
    drum_only: bool
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()

    def channel(self, name: str) -> ChannelQuality | None:
        for c in self.channels:
            if c.name == name:
                return c
        return None
