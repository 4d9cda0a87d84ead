"""Excitation tracking, order tracking and chassis motion (the second stage)."""

# the names load from their modules on first use (lazy_loader): importing the
# package costs nothing until a stage of it runs
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submod_attrs={
        "chassis": ["chassis_motion", "displacement_orders"],
        "excitation": ["FileLag", "PassReadings", "file_lag", "pass_readings", "track_excitation", "track_pass"],
        "orders": ["order_amplitudes", "sensor_corrected"],
    },
)
