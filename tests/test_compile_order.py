"""Results must not depend on which kernel numba compiles first.

numba compiles a callee inside its first compiled caller and caches that machine code; before ``ahv._jit``
made every setting explicit, ``speed_of_sound_kernel`` compiled first under the (contracting) table lookup
differed from ``us1976_kernel`` in the last bit and a test failed on a fresh machine only. Here a fresh
process with an empty numba cache compiles ``table_lookup_kernel`` (and so its callees) first, then runs the
atmosphere, force and table tests.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

WARM_LOOKUP_FIRST = """
import sys
import numpy as np
from ahv.table import ForceTable, GRIDS, table_lookup_kernel

grid = GRIDS["coarse"]
table = ForceTable(grid, np.ones((grid.n_nodes, 6)))  # synthetic data: nothing else is compiled first
v = 8.0 * 299.0
out = table_lookup_kernel(26_000.0, v, 0.05, 1.0, 1.0, 0.1, 0.2, table.kernel_arrays, 0)
assert out[6] == 0 and 0.9 < out[0] < 1.1, out  # ones, Mach-scaled weights (ahv.table.kernels.mach_weights)
import pytest

files = ["tests/test_atmosphere.py", "tests/test_forces.py", "tests/test_table.py"]
sys.exit(pytest.main(["-q", "-p", "no:cacheprovider", "-x", *files]))
"""


@pytest.mark.slow
def test_tests_pass_after_the_table_lookup_compiled_first(tmp_path):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba-cache"), "AHV_CACHE_DIR": str(tmp_path)}
    r = subprocess.run(
        [sys.executable, "-c", WARM_LOOKUP_FIRST],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    assert " passed" in r.stdout
