"""The recorder's core on plain data: sequence gaps, receive rate, parameter checks, topic choice, diagnostics."""

import doctest
import subprocess
import sys

import pytest

from lambda_common import contract as c
from lambda_common.diagnostics import ERROR, OK, WARN
from lambda_experiments import recorder_core
from lambda_experiments.recorder_core import (
    CONTRACT_TYPES,
    PARAMETER_DEFAULTS,
    BagCounts,
    RecorderCounts,
    StepLabels,
    TopicTally,
    bag_writer_options,
    completeness_gaps,
    disk_diagnostic,
    first_problem,
    fresh_bag_path,
    parameter_problem,
    parameter_problems,
    recorder_diagnostics,
    status_line,
    subscription_changes,
    subscription_depth,
    wanted_topics,
)


def test_the_core_loads_no_ros_and_its_examples_hold():
    code = (
        "import sys, doctest\n"
        "from lambda_experiments import recorder_core\n"
        "assert doctest.testmod(recorder_core).failed == 0\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
    assert doctest.testmod(recorder_core).attempted > 0


def test_the_node_module_still_exports_the_tally():
    from lambda_experiments import recorder_node

    assert recorder_node.TopicTally is TopicTally


# -- sequence gaps
def test_missing_numbers_are_gaps_and_a_repeated_number_is_no_message():
    t = TopicTally()
    taken = [t.seen(s, single_publisher=True) for s in (10, 11, 14, 14, 13, 20)]
    assert taken == [True, True, True, False, False, True]
    assert (t.received, t.gaps, t.last_seq) == (4, 2 + 5, 20)  # 12, 13 then 15..19 missing


def test_the_first_number_starts_the_count_whatever_it_is():
    t = TopicTally()
    assert t.seen(1000, single_publisher=True)
    assert (t.received, t.gaps) == (1, 0)


def test_a_message_without_number_is_the_next_in_the_sequence():
    t = TopicTally()
    for seq in (1, None, None, 4):  # the executor took 2 and 3
        assert t.seen(seq, single_publisher=True)
    assert (t.received, t.gaps) == (4, 0)
    assert not t.seen(4, single_publisher=True)


def test_unnumbered_messages_before_any_number_count_but_start_no_sequence():
    t = TopicTally()
    assert t.seen(None, single_publisher=True) and t.seen(None, single_publisher=True)
    assert (t.received, t.gaps, t.last_seq) == (2, 0, None)


def test_several_publishers_count_no_gaps_and_refuse_no_repeat():
    t = TopicTally()
    for seq in (5, 1, 5, 9, 2):
        assert t.seen(seq, single_publisher=False)
    assert (t.received, t.gaps, t.last_seq) == (5, 0, None)


# -- receive rate
def test_the_rate_is_zero_until_a_whole_window_has_passed():
    t = TopicTally()
    assert t.rate(100.0) == 0.0
    for _ in range(50):
        t.seen(None, single_publisher=False)
    assert t.rate(100.0 + recorder_core.RATE_WINDOW_S - 0.01) == 0.0


def test_the_rate_is_messages_over_the_window_and_the_next_window_starts_afresh():
    t = TopicTally()
    t.rate(0.0)
    for _ in range(400):
        t.seen(None, single_publisher=False)
    assert t.rate(2.0) == pytest.approx(200.0)
    for _ in range(150):
        t.seen(None, single_publisher=False)
    assert t.rate(3.0) == pytest.approx(200.0)  # half a window: the last rate stands
    assert t.rate(5.0) == pytest.approx(150.0 / 3.0)  # 150 messages over 2.0 .. 5.0 s
    assert t.rate(7.5) == 0.0  # nothing received in that window


# -- parameter checks
@pytest.mark.parametrize(
    ("name", "value", "text"),
    [
        ("discovery_period_s", 0.01, "discovery_period_s must be in [0.05, 60] s"),
        ("discovery_period_s", 61.0, "discovery_period_s must be in [0.05, 60] s"),
        ("flush_period_s", 0.0, "flush_period_s must be in (0, 1] s (a SIGKILL loses at most about that much)"),
        ("flush_period_s", 1.5, "flush_period_s must be in (0, 1] s (a SIGKILL loses at most about that much)"),
        ("compression", "lz4", "compression must be 'zstd' or 'none'"),
        ("max_duration_s", -1.0, "max_duration_s must be >= 0"),
        ("max_bytes", -1, "max_bytes must be >= 0"),
        ("queue_depth", 0, "queue_depth must be in [1, 100000]"),
        ("queue_depth", 100001, "queue_depth must be in [1, 100000]"),
        ("queue_s", -0.1, "queue_s must be in [0, 60] s (0: queue_depth only)"),
        ("max_rate_hz", 2e5, "max_rate_hz must be in [0, 100000] Hz"),
        ("min_free_warn_mb", -1.0, "min_free_warn_mb must be in [0, 1e7] MB"),
        ("min_free_error_mb", 2e7, "min_free_error_mb must be in [0, 1e7] MB"),
        ("topics", ["/a", "b"], "topics: topic names must be absolute ('/...'), got ['b']"),
        ("exclude", ["rosout"], "exclude: topic names must be absolute ('/...'), got ['rosout']"),
    ],
)
def test_an_invalid_value_is_refused_with_its_reason(name, value, text):
    assert parameter_problem(name, value) == text


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("discovery_period_s", 0.05),
        ("flush_period_s", 1.0),
        ("compression", "none"),
        ("max_bytes", 0),
        ("queue_depth", 100000),
        ("queue_s", 0.0),
        ("topics", [""]),
        ("topics", ["*"]),
        ("exclude", ["/rosout", ""]),
        ("output_dir", "relative/dir"),  # not checked here: a bag that cannot be created is reported then
    ],
)
def test_a_valid_value_passes(name, value):
    assert parameter_problem(name, value) == ""


def test_the_start_up_check_names_every_invalid_parameter_in_order():
    values = dict(
        topics=[""], exclude=["/rosout"], discovery_period_s=1.0, compression="lz4", max_duration_s=0.0,
        max_bytes=0, flush_period_s=2.0, queue_depth=1000, queue_s=2.0, max_rate_hz=1000.0,
        min_free_warn_mb=500.0, min_free_error_mb=50.0,
    )  # fmt: skip
    assert parameter_problems(values.__getitem__) == [
        "compression must be 'zstd' or 'none'",
        "flush_period_s must be in (0, 1] s (a SIGKILL loses at most about that much)",
    ]
    values.update(compression="zstd", flush_period_s=0.5)
    assert parameter_problems(values.__getitem__) == []


# -- which topics, how deep a queue
FLOAT = "std_msgs/msg/Float64"
GRAPH = {
    "/rosout": ["rcl_interfaces/msg/Log"],
    "/extra": [FLOAT, "std_msgs/msg/Float32"],
    "/typeless": [],
    c.EXHAUST_LAMBDA.name: ["some_other/msg/Type"],
    c.LOCKSTEP.name + "/plant_sim": ["std_msgs/msg/UInt64"],
}


def test_by_default_every_contract_topic_is_wanted_with_its_contract_type_graph_or_not():
    wanted = wanted_topics([""], [], GRAPH, CONTRACT_TYPES)
    assert wanted == {name: t.msg_type for name, t in c.TOPICS.items()}
    assert "/extra" not in wanted


def test_a_star_takes_the_graph_with_each_first_type_but_no_barrier_acknowledgement():
    wanted = wanted_topics(["*"], ["/rosout"], GRAPH, CONTRACT_TYPES)
    assert wanted == {"/extra": FLOAT, c.EXHAUST_LAMBDA.name: "some_other/msg/Type"}


def test_named_topics_are_wanted_once_their_type_is_known():
    named = [c.EXHAUST_LAMBDA.name, "/extra", "/typeless", "/not_yet", ""]
    wanted = wanted_topics(named, [""], GRAPH, CONTRACT_TYPES)
    assert wanted == {c.EXHAUST_LAMBDA.name: c.EXHAUST_LAMBDA.msg_type, "/extra": FLOAT}


def test_exclude_wins_over_a_named_topic_and_the_default_excludes_the_barrier():
    from lambda_experiments.recorder_node import DEFAULT_EXCLUDE

    assert wanted_topics(["/extra"], ["/extra"], GRAPH, CONTRACT_TYPES) == {}
    assert c.LOCKSTEP.name in CONTRACT_TYPES
    assert c.LOCKSTEP.name not in wanted_topics([""], DEFAULT_EXCLUDE, GRAPH, CONTRACT_TYPES)


@pytest.mark.parametrize(
    ("depth", "queue_s", "rate_hz", "expected"),
    [
        (1000, 2.0, 1000.0, 2000),  # 2 s at 1 kHz is more than 1000
        (1000, 0.0, 1000.0, 1000),  # queue_s 0: queue_depth only
        (50, 0.5, 33.0, 50),
        (1, 0.01, 150.0, 2),  # 1.5 messages: rounded up
        (10, 60.0, 100000.0, 100000),  # capped
    ],
)
def test_the_queue_holds_queue_s_at_the_maximum_rate_or_queue_depth(depth, queue_s, rate_hz, expected):
    assert subscription_depth(depth, queue_s, rate_hz) == expected


# -- diagnostics from counts
def _tally(received=0, gaps=0, lost=0, rate_hz=0.0) -> TopicTally:
    t = TopicTally()
    t.received, t.gaps, t.lost, t.rate_hz = received, gaps, lost, rate_hz
    return t


def _counts(**kw) -> RecorderCounts:
    base = dict(received=10, written=10, topics=2, bag="/bags/run", files=1, depth=2000, queue_s=2.0)
    return RecorderCounts(**{**base, **kw})


def test_a_complete_recording_is_ok_with_its_counts():
    tallies = {"/a": _tally(6, rate_hz=100.0), "/b": _tally(4)}
    level, message, values = recorder_diagnostics(_counts(received=10, written=9, tallies=tallies))
    assert (level, message) == (OK, "recording into /bags/run")
    assert values == dict(
        received=10, written=9, not_written=1, lost=0, write_errors=0, topics=2, bag="/bags/run", files=1, gaps=0
    )


def test_missing_messages_are_a_warn_with_per_topic_counts_where_not_zero():
    tallies = {"/b": _tally(5, gaps=3), "/a": _tally(5, lost=2), "/c": _tally(5)}
    level, message, values = recorder_diagnostics(_counts(lost=2, tallies=tallies))
    assert (level, message) == (WARN, "messages missing: 2 lost, 3 gaps (the bag is not complete)")
    assert values["gaps"] == 3 and values["lost"] == 2
    per_topic = [k for k in values if "." in k]
    assert per_topic == ["lost./a", "gaps./b"]  # by topic; /c has nothing to say
    assert values["lost./a"] == 2 and values["gaps./b"] == 3


def test_a_topic_faster_than_its_queue_holds_is_a_warn_naming_it():
    tallies = {"/slow": _tally(rate_hz=500.0), "/fast": _tally(rate_hz=1500.4)}
    level, message, _ = recorder_diagnostics(_counts(tallies=tallies, depth=2000, queue_s=2.0))
    assert (level, message) == (WARN, "queue of 2000 holds less than 2 s of /fast (1500 Hz): raise max_rate_hz")
    assert recorder_diagnostics(_counts(tallies={"/x": _tally(rate_hz=1000.0)}))[0] == OK  # exactly full


def test_the_most_severe_reason_is_the_message():
    lossy = dict(lost=1, tallies={"/a": _tally(gaps=2, rate_hz=1e5)})
    write = recorder_diagnostics(_counts(write_errors=4, last_error="/a: disk", **lossy))
    assert write[:2] == (ERROR, "4 write errors; last: /a: disk") and write[2]["last_error"] == "/a: disk"
    cannot = recorder_diagnostics(_counts(problem="cannot create bag /x: denied", write_errors=4, **lossy))
    assert cannot[:2] == (ERROR, "cannot create bag /x: denied")
    unset = recorder_diagnostics(_counts(problem="output_dir not set: not recording", write_errors=4, **lossy))
    assert unset[:2] == (WARN, "output_dir not set: not recording")
    final = recorder_diagnostics(_counts(finalise_error="could not finalise bag /b", problem="cannot x", **lossy))
    assert final[:2] == (ERROR, "could not finalise bag /b")


def test_without_a_bag_nothing_is_unwritten_and_there_are_no_files():
    counts = _counts(received=7, written=0, bag="", files=3, problem="output_dir not set: not recording")
    _, _, values = recorder_diagnostics(counts)
    assert (values["received"], values["not_written"], values["files"], values["bag"]) == (7, 0, 0, "")


def test_the_status_line_says_where_and_how_much():
    assert status_line("/bags/run", 3, 120, 118) == "/bags/run; topics 3; received 120; written 118"
    assert status_line("", 0, 0, 0) == "not recording; topics 0; received 0; written 0"


def test_a_bag_records_gaps_and_only_the_losses_beyond_them():
    tallies = {"/b": _tally(gaps=3, lost=5), "/a": _tally(gaps=2, lost=1), "/c": _tally(lost=4), "/d": _tally(9)}
    assert [(topic, n, reason.split(" ")[0]) for topic, n, reason in completeness_gaps(tallies)] == [
        ("/a", 2, "missing"),
        ("/b", 3, "missing"),
        ("/b", 2, "lost"),
        ("/c", 4, "lost"),
    ]


# -- lock-step labels
def test_a_message_of_an_announced_step_is_written_at_once_with_that_step():
    labels = StepLabels()
    assert labels.label("/a", b"x", 5_000_000) == [("/a", 5_000_000, b"x")]
    assert labels.waiting == 0


def test_messages_before_their_announcement_wait_and_take_the_next_step():
    labels = StepLabels()
    data = bytearray(b"one")
    assert labels.label("/a", data, None) == [] and labels.label("/b", b"two", None) == []
    data[:] = b"new"  # the caller's buffer is reused: what waits is a copy
    assert labels.waiting == 2
    assert labels.release(7_000_000) == [("/a", 7_000_000, b"one"), ("/b", 7_000_000, b"two")]
    assert labels.waiting == 0 and labels.release(8_000_000) == []


# -- parameters' defaults, a new bag's directory
def test_every_default_passes_its_own_check():
    assert set(recorder_core.CHECKED_PARAMETERS) <= set(PARAMETER_DEFAULTS)
    assert parameter_problems(PARAMETER_DEFAULTS.__getitem__) == []
    assert PARAMETER_DEFAULTS["exclude"] == ["/rosout", "/parameter_events", c.LOCKSTEP.name]


def test_a_new_bag_takes_output_dir_if_free_else_a_stamped_sibling(tmp_path):
    out = tmp_path / "bag"
    assert fresh_bag_path(str(out), "20260101-120000") == out
    out.mkdir()
    first = fresh_bag_path(str(out), "20260101-120000")
    assert first == tmp_path / "bag_20260101-120000"
    first.mkdir()  # a second bag in the same second (a time jump)
    assert fresh_bag_path(str(out), "20260101-120000") == tmp_path / "bag_20260101-120000_2"
    (tmp_path / "bag_20260101-120000_2").mkdir()
    assert fresh_bag_path(str(out), "20260101-120000") == tmp_path / "bag_20260101-120000_3"


def test_a_new_bag_under_home_is_expanded(monkeypatch, tmp_path):
    monkeypatch.setenv("HOME", str(tmp_path))
    assert fresh_bag_path("~/bags/run", "20260101-120000") == tmp_path / "bags" / "run"


def test_a_parameter_change_is_refused_with_its_first_problem():
    change = [("queue_s", 1.0), ("compression", "lz4"), ("queue_depth", 0)]
    assert first_problem(change) == "compression must be 'zstd' or 'none'"
    assert first_problem([("queue_s", 1.0), ("output_dir", "/tmp/x")]) == ""


def test_the_bag_writer_gets_bytes_and_a_warn_threshold_never_below_the_reserve():
    values = dict(PARAMETER_DEFAULTS, compression="none", max_duration_s=60.0, max_bytes=10**9)
    values.update(min_free_warn_mb=500.0, min_free_error_mb=50.0)
    expected = dict(compression="none", max_duration_s=60.0, max_bytes=10**9)
    expected.update(disk_warn_bytes=500_000_000, disk_stop_bytes=50_000_000)
    assert bag_writer_options(values.__getitem__) == expected
    values.update(min_free_warn_mb=10.0)  # a WARN below the reserve would come after the writer stopped
    options = bag_writer_options(values.__getitem__)
    assert options["disk_warn_bytes"] == options["disk_stop_bytes"] == 50_000_000


# -- subscriptions to make and drop
def test_subscriptions_follow_what_is_wanted_by_type_and_qos():
    have = {"/same": ("a/msg/A", 1), "/gone": ("a/msg/A", 1), "/retyped": ("a/msg/A", 1), "/qos": ("a/msg/A", 1)}
    want = {"/new": ("b/msg/B", 2), "/qos": ("a/msg/A", 2), "/same": ("a/msg/A", 1), "/retyped": ("b/msg/B", 1)}
    drop, make = subscription_changes(have, want)
    assert drop == ["/gone", "/retyped", "/qos"]
    assert make == ["/new", "/qos", "/retyped"]  # in the order wanted
    assert subscription_changes(want, want) == ([], [])


# -- the disk diagnostic
def test_the_disk_diagnostic_gives_megabytes_and_whole_seconds_left():
    level, message, values = disk_diagnostic(1, "low disk space", 191_234_567, 42.6)
    assert (level, message, values) == (WARN, "low disk space", {"free_mb": "191.2", "seconds_left": "43"})
    assert disk_diagnostic(0, "ok", 10**10, None)[2]["seconds_left"] == ""  # the write rate not known yet


@pytest.mark.parametrize(("given", "level"), [(-1, OK), (0, OK), (1, WARN), (2, ERROR), (7, ERROR)])
def test_the_disk_level_is_clamped_to_ok_warn_error(given, level):
    assert disk_diagnostic(given, "", 0, None)[0] == level


# -- counts since the current bag was opened
def test_losses_count_in_all_and_on_their_topic():
    counts = BagCounts()
    counts.add_topic("/a")
    counts.lost_on("/a", 3)
    counts.lost_on("/unknown", 2)  # no tally of its own, still a loss
    assert (counts.lost, counts.tallies["/a"].lost) == (5, 3) and "/unknown" not in counts.tallies


def test_a_new_bag_zeroes_every_count_but_keeps_the_topics_and_the_last_error():
    counts = BagCounts()
    tallies, received = counts.tallies, counts.received
    counts.add_topic("/a")
    counts.tallies["/a"].seen(1, single_publisher=True)
    counts.tallies["/a"].seen(4, single_publisher=True)
    counts.received["/a"] = 2
    counts.lost_on("/a", 1)
    counts.failed("/a: disk full")
    assert (counts.total_received, counts.write_errors, counts.tallies["/a"].gaps) == (2, 1, 2)
    counts.restart()
    assert (counts.total_received, counts.lost, counts.write_errors) == (0, 0, 0)
    assert counts.received == {"/a": 0} and counts.tallies["/a"].gaps == 0 and counts.tallies["/a"].last_seq is None
    assert counts.last_error == "/a: disk full"
    assert counts.tallies is tallies and counts.received is received  # the node's views stay valid


def test_a_topic_subscribed_again_keeps_its_counts():
    counts = BagCounts()
    counts.add_topic("/a")
    counts.received["/a"] = 7
    counts.add_topic("/a")
    assert counts.received == {"/a": 7}


def test_the_snapshot_carries_the_counts_into_the_diagnostic():
    counts = BagCounts()
    counts.add_topic("/a")
    counts.received["/a"] = 4
    counts.failed("/a: bad message")
    snap = counts.snapshot(written=3, topics=1, bag="/bags/run", files=1)
    assert (snap.received, snap.written, snap.write_errors, snap.last_error) == (4, 3, 1, "/a: bad message")
    assert recorder_diagnostics(snap)[:2] == (ERROR, "1 write errors; last: /a: bad message")


def test_rates_are_updated_for_every_topic():
    counts = BagCounts()
    for topic in ("/a", "/b"):
        counts.add_topic(topic)
    counts.update_rates(10.0)
    for _ in range(30):
        counts.tallies["/a"].seen(None, single_publisher=False)
    counts.update_rates(13.0)
    assert (counts.tallies["/a"].rate_hz, counts.tallies["/b"].rate_hz) == (10.0, 0.0)
