"""The Rerun output: each input's recording (:mod:`.log`) with its blueprint,
plots, map and byte sink, and the site's recording.

Its modules import the SDK absolutely (``import rerun as rr``), which this
package's name does not shadow; nothing is imported here, so the SDK loads
only when a recording is written."""
