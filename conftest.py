"""Collection settings shared by the test and doctest runs (``testpaths = tests ctrlkit``)."""

import importlib.util

# the compiled rigid-body step imports numba (the optional ``fast`` extra); without it there is nothing to
# collect there, and the engine runs the same step in numpy
collect_ignore = [] if importlib.util.find_spec("numba") else ["ctrlkit/rigid_body/_compiled.py"]
