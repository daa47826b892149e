"""How stages are written: indexed primvars, the joints' text layer, the asset conventions that
pipelines' validators hold stages to."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from usdfracture.meshdata import indexed


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(1, 3), st.integers(0, 400), st.integers(0, 2**31 - 1))
def test_indexed_values_rebuild_every_row_and_hold_each_once(n_owners, width, n_rows, seed):
    rng = np.random.default_rng(seed)
    pool = rng.normal(size=(5, width)).astype(np.float32)  # few distinct rows: many repeats
    values = pool[rng.integers(0, 5, n_rows)]
    owner = np.sort(rng.integers(0, n_owners, n_rows))
    for hash_rows in (None, lambda bits, own: np.zeros(len(own), np.uint64)):  # the second: all collide
        kw = {} if hash_rows is None else {"hash_rows": hash_rows}
        distinct, start, local = indexed(values, owner, n_owners, **kw)
        assert start[0] == 0 and start[-1] == len(distinct) and np.all(np.diff(start) >= 0)
        assert np.array_equal(distinct[start[owner] + local], values)  # every row rebuilt exactly
        assert np.all(local < (start[owner + 1] - start[owner]))  # indices stay in their owner's values
        for k in range(n_owners):
            own = distinct[start[k] : start[k + 1]]
            assert len(np.unique(own, axis=0)) == len(own)  # each distinct row once
            assert len(own) == len(np.unique(values[owner == k], axis=0))


def test_usd_sources_build_without_importing_trimesh(tmp_path):
    """trimesh is for mesh files and repairs: its import alone costs more than a 1 000-shard build."""
    import subprocess
    import sys

    from sources import prim_stage

    src = prim_stage(tmp_path / "ball.usda", "Sphere", radius=0.5)
    code = ("import sys, usdfracture as uf; uf.build(sys.argv[1], 20, out=sys.argv[2]); "
            "print('trimesh' in sys.modules)")
    res = subprocess.run([sys.executable, "-c", code, str(src), str(tmp_path / "o.usdc")], capture_output=True,
                         text=True, check=True)
    assert res.stdout.strip() == "False"
