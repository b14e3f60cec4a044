"""io/evaluation.py: evaluation results load back."""

import pytest

from jaxtransport.config import ConfigError
from jaxtransport.io import evaluation

from tests.helpers import _grid


@pytest.mark.slow
def test_results_load_back(tmp_path):
    res = _grid(groups=(3, 4), trials=2, steps=20, record_events=False)
    names = evaluation.write_evaluation(str(tmp_path), res, {"seed": 0})
    assert set(names) == {"evaluation.json", "evaluation.csv", "fig2a.png", "scalability.png"}
    meta, back = evaluation.load_evaluation(str(tmp_path))
    assert meta["seed"] == 0
    assert [r.as_dict() for r in back] == [r.as_dict() for r in res]
    csv = (tmp_path / "evaluation.csv").read_text().splitlines()
    assert len(csv) == 1 + 8 and csv[0].startswith("n_robots,length,mass")
    (tmp_path / "evaluation.json").write_text("{not json")
    with pytest.raises(ConfigError, match="corrupt"):
        evaluation.load_evaluation(str(tmp_path))
