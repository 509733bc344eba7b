"""rerun visual debugging: the only package that imports ``rerun``.

- :func:`slamnav.viz.recording.write_recording` — log a flight and any number of run results to
  an ``.rrd`` file (headless-safe) or a spawned viewer, with a blueprint.
- :func:`slamnav.viz.viewer.open_viewer` — open a recording (or explain how, when headless).

Entity paths are constants in :mod:`slamnav.viz.paths`; ``docs/rerun.md`` describes them.

rerun's own (Rust) log lines are off unless the user sets ``RUST_LOG``: a failing file writer
would otherwise repeat on stderr what slamnav reports as one ``OutputError`` line.
"""

import os

os.environ.setdefault("RUST_LOG", "off")
