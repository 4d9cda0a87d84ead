"""Excitation tracking, order tracking and chassis motion (the second stage)."""

from .chassis import chassis_motion, displacement_orders
from .excitation import FileLag, PassReadings, file_lag, pass_readings, track_excitation, track_pass
from .orders import order_amplitudes
from .types import ORDERS, ChassisMotion, Excitation, OrderAmplitudes

__all__ = [
    "ORDERS", "ChassisMotion", "Excitation", "FileLag", "OrderAmplitudes", "PassReadings",
    "chassis_motion", "displacement_orders", "file_lag", "order_amplitudes", "pass_readings",
    "track_excitation", "track_pass",
]
