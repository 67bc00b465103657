"""The reference recordings in bags/: small, readable by rosbags and mcap (CRCs), and telling the
story of Experiment I (EM assist cuts the lambda deficit of the load steps)."""

import math
import pathlib

from lambda_experiments import bag_reader
from lambda_experiments.experiment_report import load_run, summarise

BAGS = pathlib.Path(__file__).resolve().parents[1] / "bags"


def test_reference_bags_are_small_and_readable():
    total = sum(f.stat().st_size for f in BAGS.rglob("*") if f.is_file())
    assert total < 5 * 2**20
    for name in ("exp1_mu", "exp1_ice_only"):
        info = bag_reader.bag_info(BAGS / name)
        assert info.topics["/sim/lambda_cylinder"].count > 5000
        for mcap in info.files:
            counts = bag_reader.validate_mcap(BAGS / name / mcap)
            assert sum(counts.values()) == info.message_count


def test_reference_bags_show_the_em_assist():
    summary = summarise(load_run(BAGS / "exp1_mu"), load_run(BAGS / "exp1_ice_only"))
    ups = [r for r in summary["versus_baseline"] if r["torque_to"] > r["torque_from"]]
    assert [(r["torque_from"], r["torque_to"]) for r in ups] == [(300.0, 400.0), (300.0, 500.0)]
    for r in ups:
        assert r["lambda_deficit"] < 0.7 * r["lambda_deficit_baseline"]
        assert r["lambda_min"] >= r["lambda_min_baseline"]
    # load reductions are listed but not compared (lambda rises; the figure is log-timing noise)
    downs = [r for r in summary["versus_baseline"] if r["torque_to"] < r["torque_from"]]
    assert len(downs) == 2 and all(math.isnan(r["deficit_reduction_pct"]) for r in downs)


def test_comparison_is_blind_to_a_log_time_offset_between_the_runs():
    # the same recording as its own baseline, logged 80 ms later (no lambda_ref of its own): every
    # deficit must come out equal -- the reference is held from each run's own set-point steps
    from lambda_experiments.experiment_report import RunSeries

    run = load_run(BAGS / "exp1_mu")
    late = RunSeries(
        {k: v + 0.08 for k, v in run.t.items() if k != "lambda_ref"},
        {k: v for k, v in run.y.items() if k != "lambda_ref"},
    )
    rows = summarise(run, late)["versus_baseline"]
    assert len(rows) == 4
    for r in rows:
        assert math.isclose(r["lambda_deficit_baseline"], r["lambda_deficit"], rel_tol=1e-6, abs_tol=1e-9)
        assert r["lambda_min_baseline"] == r["lambda_min"]
