"""The Rerun output: each input's recording (:mod:`.log`) with its blueprint,
plots, map and byte sink, and the site's recording.

Its modules import the SDK absolutely (``import rerun as rr``), which this
package's name does not shadow; each loads on first use (the stub beside this
file), so the SDK loads only when a recording is written."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)
