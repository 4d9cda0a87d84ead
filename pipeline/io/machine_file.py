"""Machine files (TOML, ``[machine]`` table) and where a log's machine comes from.

The contract's precedence for a log's machine parameters: a file named on the
command line, then ``<stem>.machine.toml`` beside the log, then the ``roller``
metadata record inside the log.
"""

from __future__ import annotations

import os
import tomllib
from collections.abc import Mapping
from pathlib import Path

import tomli_w

from ..errors import InputError
from ..model.machine import KNOWN_KEYS, LIST_KEYS, Machine, MachineError
from .atomic import atomic_open, read_text
from .strict import did_you_mean, unknown_keys

#: The word ``--machine paper`` stands for the paper's case-study machine.
PAPER_KEYWORD = "paper"
MACHINE_SUFFIX = ".machine.toml"
#: Tables a machine file may hold: the machine, and an input mapping
#: (:mod:`pipeline.io.input_map`) read by the log's reader.
KNOWN_TABLES = ("machine", "input")
METADATA_SOURCE = "roller metadata record"


def repo_root() -> Path:
    """The repository root: the parent of the ``pipeline`` package."""
    return Path(__file__).resolve().parents[2]


def paper_machine_path() -> Path:
    """``data_samples/machines/paper.machine.toml`` of this repository."""
    return repo_root() / "data_samples" / "machines" / f"{PAPER_KEYWORD}{MACHINE_SUFFIX}"


def read_machine_toml(path: str | os.PathLike) -> Machine:
    """Read the ``[machine]`` table of a TOML machine file.

    Parameters
    ----------
    path : path-like
        TOML file with a ``[machine]`` table holding the contract keys
        (``m1_kg``, ``m2_kg``, ``m3_kgm2``, ``m23_kgm``, ``k2_n_per_m``,
        ``k3_n_per_m``, ``a_m``, ``b_m``, ``m0r_kgm``; optional
        ``c2_ns_per_m``, ``c3_ns_per_m``, ``machine_id`` and the other
        contract keys). Values are numbers or decimal strings, SI units; the
        amplitude settings ``m0r_settings_kgm`` and ``phase_ref_rad_settings``
        TOML lists (``m0r_settings_kgm = [2.0, 1.0]``).

    Returns
    -------
    Machine

    Raises
    ------
    InputError
        The file is missing, unreadable, not valid TOML, has no ``[machine]``
        table, or holds a key or table it should not (contract v2: a machine
        file is strict); the message names the file (and line for syntax
        errors) and the closest known key.
    MachineError
        A value is missing, not a number or not physical; the message names the
        file, the key and the value.
    """
    p = Path(path)
    doc = read_toml(p, "machine file")
    table = doc.get("machine")
    if not isinstance(table, Mapping):
        found = ", ".join(sorted(doc)) or "nothing"
        raise InputError(str(p), f"no [machine] table (found: {found})")
    problems = [f"unknown table or key [{name}] at the top level{did_you_mean(name, KNOWN_TABLES)}"
                for name in doc if name not in KNOWN_TABLES]
    problems += unknown_keys(table, KNOWN_KEYS, "[machine]")
    if problems:  # with the known keys' own problems, so that all are listed at once
        try:
            Machine.from_mapping({k: v for k, v in table.items() if k in KNOWN_KEYS})
        except MachineError as err:
            problems.append(str(err))
        raise InputError(str(p), "; ".join(problems))
    return Machine.from_mapping(table, where=str(p))


def read_toml(path: Path, what: str) -> dict:
    """The TOML document of ``path``; a syntax error names the file and line."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(str(path), f"TOML syntax error: {err}") from None


def unknown_metadata_keys(metadata: Mapping[str, object]) -> list[str]:
    """Keys of a ``roller`` metadata record the contract does not know (the
    contract ignores them, with a warning), each with the closest known key."""
    return unknown_keys(metadata, KNOWN_KEYS, "the 'roller' metadata record")


def machine_toml_text(machine: Machine, header: str = "") -> str:
    """The TOML text of ``machine``: optional ``#`` comment header, ``[machine]`` table.

    Numbers are written as TOML floats, which round-trip exactly; the
    amplitude settings (``m0r_settings_kgm``, ``phase_ref_rad_settings``) as
    TOML lists of floats.
    """
    table: dict[str, object] = {}
    if machine.machine_id:
        table["machine_id"] = machine.machine_id
    for key, value in machine.to_mapping().items():
        if key in LIST_KEYS:
            table[key] = [float(v) for v in getattr(machine, key)]
        elif key != "machine_id":
            table[key] = float(value)
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    head = "\n".join(lines) + ("\n\n" if lines else "")
    return head + tomli_w.dumps({"machine": table})


def write_machine_toml(path: str | os.PathLike, machine: Machine, header: str = "") -> None:
    """Write ``machine`` as a machine file, atomically.

    Parameters
    ----------
    path : path-like
        Destination; its folder must exist.
    machine : Machine
    header : str, optional
        Free text written as ``#`` comment lines above the table.
    """
    with atomic_open(path, "wb") as fh:
        fh.write(machine_toml_text(machine, header).encode("utf-8"))


def beside_log_path(log_path: str | os.PathLike) -> Path:
    """``<stem>.machine.toml`` in the log's folder (``run7.mcap`` -> ``run7.machine.toml``)."""
    p = Path(log_path)
    return p.with_name(p.stem + MACHINE_SUFFIX)


def machine_from_cli(value: str | os.PathLike) -> tuple[Machine, str]:
    """The machine named by ``--machine VALUE``: a file, or the word ``paper``.

    ``paper`` selects the shipped ``paper.machine.toml``; when that file is not
    there (an installed package without the data folder) it falls back to
    :meth:`Machine.paper`, which holds the same corrected values.
    """
    if str(value) == PAPER_KEYWORD:
        p = paper_machine_path()
        if p.is_file():
            return read_machine_toml(p), f"--machine paper ({p})"
        return Machine.paper(), "--machine paper (built-in Machine.paper())"
    return read_machine_toml(value), f"--machine {value}"


def resolve_machine(
    log_path: str | os.PathLike,
    cli_machine_file: str | os.PathLike | None,
    metadata: Mapping[str, object] | None,
) -> tuple[Machine, str]:
    """The machine for one log, by the contract's precedence.

    Parameters
    ----------
    log_path : path-like
        The log being analyzed.
    cli_machine_file : path-like or None
        ``--machine FILE`` (or the word ``paper``); wins over everything.
    metadata : mapping or None
        The log's ``roller`` metadata record (decimal strings), if any.

    Returns
    -------
    machine : Machine
    source : str
        Where it came from, in words, for the summary.

    Raises
    ------
    InputError
        None of the three places holds a machine; the message names them.
    MachineError
        The chosen source holds a bad value (named with file and key).
    """
    if cli_machine_file is not None and str(cli_machine_file) != "":
        return machine_from_cli(cli_machine_file)
    beside = beside_log_path(log_path)
    if beside.is_file():
        return read_machine_toml(beside), f"machine file beside the log ({beside})"
    if metadata:
        where = f"{log_path}: roller metadata"
        return Machine.from_mapping(metadata, where=where), METADATA_SOURCE
    raise InputError(
        str(log_path),
        "no machine parameters: no --machine FILE on the command line, no "
        f"{beside.name} beside the log, no 'roller' metadata record in the file",
    )
