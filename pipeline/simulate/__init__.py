"""The roller simulator: simulated field logs with known ground truth.

``simulate_run(machine, passes, sensors, seed, t0_ns)`` gives a
:class:`~pipeline.recording.Recording` and its truth dict;
``python -m pipeline.simulate.samples OUTDIR`` regenerates ``data_samples/``.
"""

from .profiles import PassSpec, soil_damping_ns_per_m
from .run import simulate_run
from .sensors import SensorSpec
from .soil import Gradient, RandomField, SoftSpot, Step

__all__ = ["Gradient", "PassSpec", "RandomField", "SensorSpec", "SoftSpot", "Step",
           "simulate_run", "soil_damping_ns_per_m"]
