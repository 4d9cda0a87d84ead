"""What the docs say of one output column (:class:`Column`): the pass tables'
(:mod:`.tables.columns`) and the map files' (:mod:`.map.columns`) are made of it."""

from __future__ import annotations

from typing import NamedTuple


class Column(NamedTuple):
    """One output column: name, unit (SI; "" when it has none), description, and
    the dtype a pandas user gets from ``pd.read_parquet`` (for the docs)."""

    name: str
    unit: str
    description: str
    pandas: str = "float64"
