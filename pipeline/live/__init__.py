"""``python -m pipeline live``: analyse a log while the logger writes it.

- :mod:`.source`: the files of the source and their growth (a bounded poll);
- :mod:`.state`: one growing file's passes, analysed as they close;
- :mod:`.store`: the tables rewritten after every pass, and the resume state;
- :mod:`.stream`: the live view, a Rerun gRPC stream on the loopback;
- :mod:`.runner`: the loop, its end, and the final offline analysis.

The submodules load on first use, so the command line's ``--help`` does not
wait for the stages.
"""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)
