"""The map outputs: the cells a figure or a recording draws, the site's map
files (``cells.*``, ``cells_ic.csv``), their tables and their column docs.

Nothing is imported here, so pyarrow and shapely load only with the map files."""
