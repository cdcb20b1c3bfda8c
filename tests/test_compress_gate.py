"""The compression gate: a learned chance that a slice separates (hybridnest/search/compress_gate.py)."""

import json

import numpy as np
import pytest

from conftest import EXAMPLES
from hybridnest import load_instance
from hybridnest.search import driver
from hybridnest.search.compress_gate import FEATURES, RECENT, RECENT_PRIOR, CompressionGate, Record, auc, features
from hybridnest.search.config import SearchConfig
from hybridnest.verify import layout_problems


def test_auc_counts_the_pairs_ranked_right():
    y = np.array([0, 0, 1, 1])
    assert auc(np.array([0.1, 0.2, 0.3, 0.4]), y) == 1.0 and auc(np.array([0.4, 0.3, 0.2, 0.1]), y) == 0.0
    assert auc(np.array([0.1, 0.3, 0.2, 0.4]), y) == 0.75


def test_a_fitted_gate_ranks_by_what_decides_and_survives_its_file(tmp_path):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(600, len(FEATURES)))
    y = x[:, 0] - 0.5 * x[:, 3] + 0.3 * rng.normal(size=600) > 0
    gate = CompressionGate.fit(x, y)
    assert auc(gate.chance(x), y) > 0.95 and gate.weights[0] > 0 > gate.weights[3]
    path = tmp_path / "gate.json"
    gate.save(path, {"kits": "test"})
    assert np.allclose(CompressionGate.load(path).chance(x), gate.chance(x))
    d = json.loads(path.read_text())
    d["features"] = d["features"][:-1]
    path.write_text(json.dumps(d))
    with pytest.raises(ValueError, match="other features"):
        CompressionGate.load(path)


def test_features_read_the_slice_against_the_workers_best_and_its_record():
    x = features(0.8, 0.7, 0.01, 8, 0.25)   # a best below the layout's own counts as the layout's
    assert len(x) == len(FEATURES) and x[3] == 1.0 and np.isclose(x[2], np.log(0.8 / 0.99)) and x[-1] == 0.25
    record = Record()
    assert record.share == RECENT_PRIOR
    for k in range(RECENT + 3):
        record.add(k < 3)   # the first three separated and fell out of the record
    assert record.share == 0.0


def test_the_shipped_gate_judges_larger_slices_of_denser_layouts_less_likely_to_separate():
    gate = CompressionGate.load()
    ratios = np.geomspace(2.5e-4, 5e-3, 6)
    by_ratio = gate.chance(np.array([features(0.75, 0.75, r, 8, 0.7) for r in ratios]))
    by_density = gate.chance(np.array([features(d, 0.8, 0.002, 8, 0.7) for d in (0.6, 0.7, 0.8)]))
    assert (np.diff(by_ratio) < 0).all() and (np.diff(by_density) < 0).all()


def test_the_driver_reports_its_compressions_and_a_closed_gate_tries_none(tmp_path):
    inst = load_instance(EXAMPLES / "land4.json")
    seen = []
    hooks = driver.Hooks(on_compression=lambda x, separated, moves: seen.append((x, separated, moves)))
    driver.run_worker(inst, 0, 0, None, 600, SearchConfig(), hooks=hooks)
    assert seen and all(len(x) == len(FEATURES) and moves > 0 for x, _, moves in seen)
    closed = tmp_path / "closed.json"   # a chance of e^-50 for every slice
    CompressionGate(np.zeros(len(FEATURES)), np.ones(len(FEATURES)), np.zeros(len(FEATURES)), -50.0).save(closed)
    seen.clear()
    res = driver.run_worker(inst, 0, 0, None, 600, SearchConfig(compress_gate=0.2, compress_gate_file=str(closed)),
                            hooks=hooks)
    assert seen == [] and res.moves == 600 and layout_problems(inst, res.layout) == []


@pytest.mark.parametrize("bad", [{"compress_gate": -0.1}, {"compress_gate": 1.0}, {"compress_gate_file": "no/such.json"}])
def test_compress_gate_is_a_chance_below_one_from_a_file_that_exists(bad):
    with pytest.raises(ValueError, match="compress_gate"):
        SearchConfig.from_dict(bad)
