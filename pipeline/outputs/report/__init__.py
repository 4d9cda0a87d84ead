"""``report.html``: the page (:mod:`.page`) and its sections, figures and words.

Each submodule loads on first use (the stub beside this file), so matplotlib
loads only with a module that draws."""

import lazy_loader as lazy

__getattr__, __dir__, __all__ = lazy.attach_stub(__name__, __file__)
