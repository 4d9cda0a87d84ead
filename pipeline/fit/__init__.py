"""The ``k1`` fit per pass, its interval and status, the compaction curve, the
operating advice and the 1-DOF readings."""

# the names load from their modules on first use (lazy_loader): importing the
# package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "compaction": ["compaction_curve"],
        "passfit": ["fit_pass"],
        "soil_amplitude": ["amplitude_dependence"],
        "sweep_envelopes": ["compared_envelopes"],
        "timefit": ["fit_k1"],
        "track_file": ["complete_tracks"],
    },
)
