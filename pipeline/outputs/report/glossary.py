"""The report's glossary: the field's words and the report's, in a line each."""

from __future__ import annotations

import html

#: (term, meaning), in the order a reader meets them.
GLOSSARY = (
    ("pass", "one drive of the roller over a lane with the vibrator on: run-up, steady "
             "operation, run-down"),
    ("lane", "the strip one drive covers; passes whose drum tracks overlap by GNSS are one "
             "lane (without position the passes stand in file order)"),
    ("k1", "the soil's stiffness under the drum (MN/m): the soil spring of the roller's "
           "model, fitted per pass"),
    ("95 % interval", "where k1 lies with 95 % confidence, machine-file and sensor "
                      "tolerances included"),
    ("stiffness track", "k1 every 0.1 s along the pass from the drum's response at the "
                        "operating frequency; it locates soft zones the pass's single k1 "
                        "averages away"),
    ("soft zone", "a stretch of the track whose whole interval lies below the pass's own "
                  "k1 interval: located in log time (and metres where the log has position)"),
    ("weak point", "a track point whose 95 % interval reaches beyond ±25 % of its k1"),
    ("sweep, run-up, run-down", "the vibrator's speed rising to and falling from its "
                                "operating speed; crossing the drum-soil resonance is what "
                                "determines k1"),
    ("drum-soil resonance (f_n3)", "the frequency at which the drum bounces on the soil; "
                                   "rollers run above it (post-resonant)"),
    ("f_op, vpm", "the vibrator's operating frequency, in Hz and in vibrations per minute"),
    ("lift-off", "the drum leaves the soil in part of each cycle: the linear model no longer "
                 "holds; lower the amplitude"),
    ("amplitude, eccentric moment", "the vibrator's setting (m0r, kg m): a lower one "
                                    "shakes less"),
    ("CMV, RMV, CCV", "the industry's compaction indicators from the drum's harmonics"),
    ("status", "ok (k1 reported), not_identifiable (the data cannot tell k1), "
               "loss_of_contact, model_misfit, bad_data, incomplete"),
)


def glossary() -> str:
    """The glossary as a folded HTML definition list."""
    items = "".join(f"<dt>{html.escape(t)}</dt><dd>{html.escape(m)}</dd>" for t, m in GLOSSARY)
    return ('<details id="glossary"><summary>Glossary: the words of this report</summary>'
            f'<dl class="glossary">{items}</dl></details>')
