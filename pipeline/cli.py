"""Command line: ``python -m pipeline {modes,frf,analyze,live} ...``.

``modes`` and ``frf`` are the design engineer's tools, usable before any log
exists; ``analyze`` runs the field-log pipeline (:mod:`pipeline.batch`);
``live`` runs it on a log while the logger writes it (:mod:`pipeline.live`).
Every error prints one line on stderr and exits with status 2. Each command
loads only what it runs, when it runs it, so ``--help`` answers at once.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

import lazy_loader as lazy

# the package: the model, the machine file and the commands load through it on
# a command's first use of them, so --help and a usage error load none of them
import pipeline

from .errors import PipelineError

if TYPE_CHECKING:
    from .model import Machine

# a proxy: this module loads first, and an import here would load numpy before
# any log is read, for --help and a usage error too (they answer without it)
np = lazy.load("numpy")

EXIT_USAGE = 2
#: Upper bound on ``--omega`` grid points (10^7 rows is already ~1 GB of CSV).
MAX_FRF_POINTS = 10_000_000
FRF_COLUMNS = (
    "omega_rad_s", "a1_mm", "ax_mm", "aphi_rad", "u_front_mm", "u_rear_mm",
    "a1_phase_deg", "ax_phase_deg", "aphi_phase_deg", "u_front_phase_deg", "u_rear_phase_deg",
)


class CliError(Exception):
    """A bad command line value; printed as one line."""


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def _positive_float(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: not a number") from None
        if not math.isfinite(v) or v <= 0:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: must be a finite number > 0")
        return v
    return parse


def _nonneg_float(name: str):
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: not a number") from None
        if not math.isfinite(v) or v < 0:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: must be a finite number >= 0")
        return v
    return parse


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: must be >= 1")
    return v


def parse_omega_grid(text: str) -> np.ndarray:
    """``START:STOP:STEP`` (rad/s) to a grid from START to STOP inclusive.

    STOP is included when it lies on the grid (to 1e-9 of a step).

    Examples
    --------
    >>> parse_omega_grid("0:1:0.25")
    array([0.  , 0.25, 0.5 , 0.75, 1.  ])
    """
    parts = text.split(":")
    if len(parts) != 3:
        raise CliError(f"--omega {text!r}: expected START:STOP:STEP in rad/s")
    try:
        start, stop, step = (float(p) for p in parts)
    except ValueError:
        raise CliError(f"--omega {text!r}: START, STOP and STEP must be numbers") from None
    if not all(math.isfinite(v) for v in (start, stop, step)):
        raise CliError(f"--omega {text!r}: values must be finite")
    if start < 0 or step <= 0 or stop < start:
        raise CliError(f"--omega {text!r}: need 0 <= START <= STOP and STEP > 0")
    n = math.floor((stop - start) / step + 1e-9) + 1
    if n > MAX_FRF_POINTS:
        raise CliError(f"--omega {text!r}: {n} points, more than {MAX_FRF_POINTS}")
    return start + step * np.arange(n)


def _load_machine(value: str) -> tuple[Machine, str]:
    return pipeline.io.machine_file.machine_from_cli(value)


def _shape_table(shapes: np.ndarray) -> np.ndarray:
    """Mode shapes scaled so the largest entry of each is +1 (display only)."""
    idx = np.argmax(np.abs(shapes), axis=0)
    return shapes / shapes[idx, np.arange(shapes.shape[1])]


def cmd_modes(args: argparse.Namespace) -> int:
    machine, source = _load_machine(args.machine)
    modes = pipeline.model.natural_modes(machine, args.k1)
    shapes = _shape_table(modes.shapes)
    if args.json:
        doc = {
            "machine": source,
            "machine_id": machine.machine_id,
            "k1_n_per_m": args.k1,
            "shape_scaling": "largest entry of each mode = 1; entries [x1 m, x m, phi rad]",
            "modes": [
                {
                    "mode": j + 1,
                    "omega_n_rad_s": float(modes.omega_n_rad_s[j]),
                    "f_n_hz": float(modes.f_n_hz[j]),
                    "shape": {"x1_m": float(shapes[0, j]), "x_m": float(shapes[1, j]),
                              "phi_rad": float(shapes[2, j])},
                }
                for j in range(3)
            ],
        }
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
        return 0
    out = [
        f"machine: {machine.machine_id or '(no id)'} from {source}",
        f"k1 = {args.k1:.6g} N/m; undamped natural frequencies and mode shapes",
        "(shapes over [x1 (m), x (m), phi (rad)], scaled so the largest entry is 1)",
        f"{'mode':<6}{'omega_n (rad/s)':>16}{'f_n (Hz)':>11}{'x1':>11}{'x':>11}{'phi':>11}",
    ]
    for j in range(3):
        out.append(
            f"{'n' + str(j + 1):<6}{modes.omega_n_rad_s[j]:>16.4f}{modes.f_n_hz[j]:>11.4f}"
            + "".join(f"{shapes[i, j]:>11.4f}" for i in range(3))
        )
    sys.stdout.write("\n".join(out) + "\n")
    return 0


def frf_table(machine: Machine, k1_n_per_m: float, omega_rad_s: np.ndarray,
              c1_ns_per_m: float = 0.0) -> np.ndarray:
    """Rows of :data:`FRF_COLUMNS`: magnitudes (mm, rad) and phases (deg) vs the force.

    Phase is that of ``X`` in ``Im(X exp(i omega t))`` against the force
    ``m0r omega^2 sin(omega t)``; undamped amplitudes are 0 or 180 deg.
    """
    try:
        r = pipeline.model.steady_response(machine, k1_n_per_m, omega_rad_s, c1_ns_per_m)
    except np.linalg.LinAlgError:
        raise CliError(
            "--omega grid hits an undamped natural frequency exactly; shift the grid "
            "or give --c1"
        ) from None
    cols = [r.x1_m, r.x_m, r.phi_rad, r.u_front_m, r.u_rear_m]
    scale = [1e3, 1e3, 1.0, 1e3, 1e3]
    mags = [np.abs(c) * s for c, s in zip(cols, scale, strict=True)]
    phases = [np.degrees(np.angle(c)) for c in cols]
    return np.column_stack([r.omega_rad_s, *mags, *phases])


def cmd_frf(args: argparse.Namespace) -> int:
    machine, _ = _load_machine(args.machine)
    omega = parse_omega_grid(args.omega)
    table = frf_table(machine, args.k1, omega, args.c1)
    buf = io.StringIO()
    buf.write(",".join(FRF_COLUMNS) + "\n")
    np.savetxt(buf, table, delimiter=",", fmt="%.10g")
    try:
        with pipeline.io.atomic.atomic_open(args.out, "w", encoding="utf-8", newline="") as fh:
            fh.write(buf.getvalue())
    except OSError as err:
        raise CliError(f"{args.out}: cannot write: {err.strerror or err}") from None
    if not args.quiet:
        sys.stderr.write(f"wrote {len(omega)} rows to {args.out}\n")
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    try:
        # on first use: pulls in the whole pipeline, which modes/frf do not need
        batch = pipeline.batch
    except ModuleNotFoundError as err:
        if err.name == "pipeline.batch":
            raise CliError("analyze is not available: the pipeline.batch module is missing") from None
        raise
    return int(batch.run_analyze(args))


def cmd_live(args: argparse.Namespace) -> int:
    # on first use: the stages and writers load only for this command
    return int(pipeline.live.run_live(args))


def _add_live(sub, machine_help: str) -> None:
    lv = sub.add_parser("live", help="analyze a log while it is written (a growing file, "
                        "or a folder a logger rotates its files into)")
    lv.add_argument("source", metavar="SOURCE", help="a log file being written, or a folder")
    lv.add_argument("--out", required=True, metavar="DIR", help="output folder")
    lv.add_argument("--idle-exit", type=_positive_float("--idle-exit"), default=None,
                    metavar="S", help="end (exit 0) once SOURCE has not grown for S seconds")
    lv.add_argument("--serve", action="store_true",
                    help="stream to a Rerun viewer over gRPC (rerun --connect URL)")
    lv.add_argument("--bind", default="127.0.0.1", metavar="ADDR",
                    help="address the stream listens on (default 127.0.0.1, this machine only)")
    lv.add_argument("--port", type=_positive_int, default=9876, metavar="N",
                    help="port of the stream (default 9876)")
    lv.add_argument("--machine", default=None, help=machine_help + "; wins over all others")
    lv.add_argument("--input", default=None, metavar="FILE",
                    help="input mapping (TOML, [input] table) for logs not written to the "
                         "contract")
    lv.add_argument("--cell", type=_positive_float("--cell"), default=None, metavar="M",
                    help="map cell size in metres, for logs with GNSS position (default 0.5)")
    lv.add_argument("--quiet", action="store_true", help="no progress output")
    lv.set_defaults(func=cmd_live)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m pipeline",
                description="Vibratory roller field-test pipeline and the corrected 3-DOF model.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    machine_help = "machine file (TOML, [machine] table) or the word 'paper'"

    m = sub.add_parser("modes", help="natural frequencies and mode shapes at one k1")
    m.add_argument("--machine", required=True, help=machine_help)
    m.add_argument("--k1", required=True, type=_positive_float("--k1"), help="soil stiffness (N/m)")
    m.add_argument("--json", action="store_true", help="print JSON instead of a table")
    m.set_defaults(func=cmd_modes)

    f = sub.add_parser("frf", help="steady-state amplitudes over an omega grid, to CSV")
    f.add_argument("--machine", required=True, help=machine_help)
    f.add_argument("--k1", required=True, type=_positive_float("--k1"), help="soil stiffness (N/m)")
    f.add_argument("--c1", default=0.0, type=_nonneg_float("--c1"),
                   help="soil viscous damping (N s/m), default 0")
    f.add_argument("--omega", required=True, help="START:STOP:STEP in rad/s, STOP included")
    f.add_argument("--out", required=True, help="CSV file to write")
    f.add_argument("--quiet", action="store_true", help="no progress line")
    f.set_defaults(func=cmd_frf)

    a = sub.add_parser("analyze", help="analyze field logs (*.mcap, *.csv) into DIR")
    a.add_argument("paths", nargs="+", metavar="PATH", help="log files or folders")
    a.add_argument("--out", required=True, metavar="DIR", help="output folder")
    a.add_argument("--machine", default=None, help=machine_help + "; wins over all others")
    a.add_argument("--input", default=None, metavar="FILE",
                   help="input mapping (TOML, [input] table) for logs not written to the "
                        "contract; wins over an [input] table in the machine file")
    a.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                   help="local worker processes: several inputs in parallel, or the passes of a "
                        "single input (default: every core this process may use)")
    a.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="Dask scheduler address; runs on that cluster instead")
    a.add_argument("--cell", type=_positive_float("--cell"), default=None, metavar="M",
                   help="map cell size in metres, for logs with GNSS position (default 0.5)")
    a.add_argument("--target-k1", type=_positive_float("--target-k1"), default=None,
                   metavar="N_PER_M", help="the lot's target k1 (N/m): the map's statistics "
                   "give the share of area at or above it")
    a.add_argument("--target-passes", type=_positive_int, default=None, metavar="N",
                   help="the lot's target pass count: the share of area with at least N passes")
    a.add_argument("--spot-tests", default=None, metavar="FILE",
                   help="CSV of spot tests (latitude_deg, longitude_deg, test_type, "
                   "modulus_mpa): their cells' k1 and a regression of the modulus on it")
    a.add_argument("--lot", default=None, metavar="FILE",
                   help="GeoJSON polygons of the lots (properties name, target_passes, "
                   "target_k1_n_per_m, target_modulus_mn_per_m2, poisson_ratio): statistics "
                   "per lot over its area and the areas to roll again; its targets win over "
                   "--target-k1 and --target-passes")
    a.add_argument("--quiet", action="store_true", help="no progress output")
    a.add_argument("--resume", action="store_true",
                   help="add the inputs to the site DIR holds, analysing only those whose "
                   "results there are not up to date")
    a.set_defaults(func=cmd_analyze)
    _add_live(sub, machine_help)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    # MachineError is a ValueError (imported here it would load the model for --help)
    except (CliError, PipelineError, ValueError, OSError) as err:
        sys.stderr.write(f"error: {err}\n")
        return EXIT_USAGE
