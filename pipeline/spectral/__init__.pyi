"""What ``pipeline.spectral`` exposes, each loaded on first use: its ``__init__``
(``lazy_loader.attach_stub``) reads this file, as type checkers do."""

# not listed as modules: ``indicators`` and ``spectrogram`` are the functions of those names
from . import curves as curves
from . import peaks as peaks
from .curves import response_curves as response_curves
from .indicators import contact_distortion as contact_distortion
from .indicators import indicators as indicators
from .indicators import judged_indicators as judged_indicators
from .indicators import peak_downward_accel as peak_downward_accel
from .peaks import find_peaks as find_peaks
from .spectrogram import spectrogram as spectrogram
