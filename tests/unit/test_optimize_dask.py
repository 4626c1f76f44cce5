"""flexfin optimize's time-domain evaluations on a Dask cluster (the one
the tests share: a scheduler and 2 single-thread worker processes on
127.0.0.1, tests/unit/conftest.py) give what local workers give."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("distributed")

from test_optimize import one_hinge_spec  # noqa: E402

from flexfin.optimize import optimize  # noqa: E402

# The linear model's per-evaluation LinearRangeWarning (outside its range of
# validity, docs/linear.md) is not what these tests look at.
pytestmark = pytest.mark.filterwarnings("ignore::flexfin.errors.LinearRangeWarning")


@pytest.mark.xdist_group("dask-cluster")
def test_confirmations_on_a_dask_cluster_match_the_local_ones(dask_cluster, tmp_path):
    spec = one_hinge_spec(model="linear-then-nonlinear", confirm=2, refine=0, budget=20)
    spec["set"] = {"foil": {"panels": 40}, "solver": {"steps_per_cycle": 20, "max_cycles": 2,
                                                      "min_cycles": 1}}
    spec["objective"] = {"maximize": "eta_actuator", "constraints": ["Ct >= 0.3"]}
    local = optimize(spec, tmp_path / "local", workers=0, figures=False)
    remote = optimize(spec, tmp_path / "remote", scheduler=dask_cluster.address,
                      figures=False)
    a, b = (json.loads(d.attrs["summary_json"])["confirmations"] for d in (local, remote))
    assert len(a) == len(b) == 2
    for x, y in zip(a, b):
        assert x["variables"] == y["variables"]
        for key in ("Ct", "eta_actuator", "A_star"):
            np.testing.assert_allclose(y["nonlinear"][key], x["nonlinear"][key], rtol=1e-12)
    assert sorted(p.name for p in (tmp_path / "remote" / "cases").glob("case-*.nc")) == \
        sorted(p.name for p in (tmp_path / "local" / "cases").glob("case-*.nc"))
