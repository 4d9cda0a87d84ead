"""The per-recording chain, declared once (:mod:`.declared`), and its one runner.

``analyze``, ``live``, the notebook, the benchmarks and the tests run the
same definition through :func:`analyze_file` (a whole recording) or
:func:`analyze_pass` (one pass, as ``live`` does when it closes); the
benchmarks time its stages through :mod:`pipeline.hooks`.
"""

# the names load from their modules on first use (lazy_loader): importing the
# package costs nothing until a recording reaches it
import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach(
    __name__,
    submodules=["declared", "runner", "steps_file", "steps_pass"],
    submod_attrs={
        "declared": ["FILE_STAGES", "PASS_STAGES", "REDUCE_STAGES", "Stage"],
        "runner": ["ANALYSIS_FAILED", "analyze_file", "analyze_pass", "failed_pass",
                   "single_threaded_blas"],
    },
)
