"""One physics-label cache for the whole test session.

The grasp trials of an object's rest pose are the generator's main cost. The test sets share their
objects, so each rest pose is tried once per session rather than once per generated set. Labels
read back from the cache are the ones the trials gave (``tests/data/test_physics_labels.py``).
"""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

LABEL_CACHE = Path(tempfile.mkdtemp(prefix='geolang-test-labels-'))
atexit.register(shutil.rmtree, LABEL_CACHE, True)
