"""Passes of a recording (markers, else speed, else drum energy) and their data quality."""

# the names load from their modules on first use (lazy_loader): importing the
# package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "passes": ["ENERGY_SETTINGS", "SPEED_SETTINGS", "file_end_s", "split_passes"],
        "profile": ["ProfileSettings"],
        "quality": ["pass_quality"],
    },
)
