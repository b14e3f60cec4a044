"""evolution/hooks.py: islands migrate between chunks and resume bit for bit."""

import numpy as np
import pytest

from jaxtransport.config import ConfigError
from jaxtransport.io import driver, rundir as R

from tests.helpers import SMALL


def test_islands_migrate_between_chunks_and_resume_bit_for_bit(tmp_path):
    """migrate_every 2: after generation 2 the checkpoint is the independent
    runs' populations with run r's 2 elites in the last rows of run r + 1;
    the runs then differ from independent ones, and a resume across the
    migration is the uninterrupted run, bit for bit."""
    free, isl, res = (str(tmp_path / x) for x in ("free", "isl", "res"))
    islands = SMALL.replace(migrate_every=2, migrants=2)
    driver.evolve(free, SMALL.replace(generations=2), progress=False)
    driver.evolve(isl, islands.replace(generations=2), progress=False)
    a = R.load_checkpoint(free, SMALL).pops
    b = R.load_checkpoint(isl, islands).pops
    np.testing.assert_array_equal(b[:, :6], a[:, :6])
    np.testing.assert_array_equal(b[1, 6:], a[0, :2])
    np.testing.assert_array_equal(b[0, 6:], a[1, :2])
    np.testing.assert_array_equal(R.load_stats(isl), R.load_stats(free))  # generations 0-1: no migration yet
    driver.evolve(free, SMALL, resume=True, progress=False)
    driver.evolve(isl, islands, resume=True, progress=False)
    driver.evolve(res, islands, progress=False)  # uninterrupted
    assert not np.array_equal(R.load_stats(isl)[:, 2:], R.load_stats(free)[:, 2:])
    np.testing.assert_array_equal(R.load_stats(res), R.load_stats(isl))
    np.testing.assert_array_equal(R.load_checkpoint(res, islands).pops, R.load_checkpoint(isl, islands).pops)
    for changes, message in ((dict(migrate_every=3), "multiple of checkpoint_every"),
                             (dict(migrate_every=2, runs=1), "runs >= 2"),
                             (dict(migrate_every=2, migrants=3), r"migrants must be in 1\.\.2"),
                             (dict(migrate_every=2, migrants=0), "migrants must be in")):
        with pytest.raises(ConfigError, match=message):
            SMALL.replace(**changes).validate()
    with pytest.raises(ConfigError, match="migrate_every"):  # not silently changed on resume
        driver.evolve(isl, SMALL.replace(generations=6), resume=True, progress=False)
