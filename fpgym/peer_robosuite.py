"""Deprecated alias of :mod:`fpgym.tools.peer_robosuite`, for one release (:mod:`fpgym._aliases`).

Run by path (``peer/bin/python fpgym/peer_robosuite.py``) it runs the moved script; that interpreter may have no
fpgym, so this file imports fpgym only when it is imported.
"""

if __name__ == "__main__":
    import os
    import runpy
    import warnings

    warnings.warn("fpgym/peer_robosuite.py is deprecated and goes in the next release; run "
                  "fpgym/tools/peer_robosuite.py instead", DeprecationWarning, stacklevel=1)
    runpy.run_path(os.path.join(os.path.dirname(os.path.abspath(__file__)), "tools", "peer_robosuite.py"),
                   run_name="__main__")
else:
    from fpgym._aliases import alias

    alias(__name__)
