"""The run's tables and their column definitions: ``passes.*``, ``k1_track.*``,
``summary.json``, and the column table behind their metadata and ``docs/outputs.md``.

Nothing is imported here, so reaching one module does not load the others' pyarrow."""
