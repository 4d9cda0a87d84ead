"""``report.html``: the page (:mod:`.page`) and its sections, figures and words.

Nothing is imported here, so matplotlib loads only with a module that draws."""
