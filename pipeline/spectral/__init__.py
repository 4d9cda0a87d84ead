"""Spectra, measured response curves, resonance candidates and meter indicators."""

# the names load from their modules on first use (lazy_loader): importing the
# package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "curves": ["response_curves"],
        "indicators": ["contact_distortion", "indicators", "peak_downward_accel"],
        "peaks": ["find_peaks"],
        "spectrogram": ["spectrogram"],
    },
)
