"""Tools on top of everything: measurements and figures, never imported by the library below.

* :mod:`fpgym.tools.speed` — the speed benchmark suite (``python -m fpgym.tools.speed``).
* :mod:`fpgym.tools.peer_robosuite` — its robosuite Wipe row, run by path by another interpreter.
* :mod:`fpgym.tools.plots` — matplotlib figures of episodes (extra ``viz``).
* :mod:`fpgym.tools.pins` — the expert's pinned scorecards per id and version (``python -m fpgym.tools.pins``).
* :mod:`fpgym.tools.drift` — what a dependency release would move, measured in a candidate environment
  (``python -m fpgym.tools.drift``).
* :mod:`fpgym.tools.outputs` — where the scripts write (``results/`` by default) and the ``wrote PATH`` lines.
* :mod:`fpgym.tools.cli` — what the data scripts share: one-line errors with exit status 2.
"""
