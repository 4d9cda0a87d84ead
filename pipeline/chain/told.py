"""The runner's collector of one recording's diagnostics, in the order met."""

from __future__ import annotations

from collections.abc import Callable

from ..results.diagnostic import Diagnostic, of_data_issue


class Told:
    """A recording's diagnostics: the reader's first, then each stage's.

    Parameters
    ----------
    source : str
        The recording's name (each diagnostic's ``file``).
    data_issues : sequence of DataIssue
        The reader's warnings (:attr:`pipeline.recording.Recording.warnings`).
    """

    def __init__(self, source: str, data_issues=()) -> None:
        self.source = source
        self.diagnostics: list[Diagnostic] = [of_data_issue(w) for w in data_issues]

    def note(self, text: str, pass_no: int | None = None, t_s: float | None = None,
             t_end_s: float | None = None, channel: str = "",
             severity: str = "WARN") -> None:
        """Add one diagnostic (file-wide when ``pass_no`` and ``t_s`` are None)."""
        self.diagnostics.append(Diagnostic(text, self.source, channel, pass_no, t_s, t_end_s,
                                           severity))

    def noter(self, pass_no: int | None = None, t_s: float | None = None
              ) -> Callable[[str], None]:
        """The one-argument function that notes a text there (numeric warnings, maps)."""
        return lambda text: self.note(text, pass_no, t_s)

    def at(self, t_s: float | None) -> Callable[[str], None]:
        """The function that notes a text at ``t_s`` (s; None: file-wide)."""
        return self.noter(None, t_s)

    def of_pass(self, window, texts) -> None:
        """A pass's own warnings (its ``warnings`` column), at its window."""
        for text in texts:
            self.note(text, window.index, float(window.t_start_s), float(window.t_end_s))
