"""huepick.arm.PulseTrace: a recording of PCA9685 writes replayed as per-servo step functions;
read_trace: the simulator's trace CSV as its rows."""
import io

import pytest

from huepick.arm import SERVOS, PulseTrace, read_trace

# Channels deliberately not in servo order, so that a trace read by position would fail.
CHANNELS = {"base": 5, "shoulder": 0, "elbow": 1, "wrist": 2, "roll": 3, "grip": 4}
UNUSED_CHANNEL = 9


def settings():
    found = {}
    for servo, channel in CHANNELS.items():
        found.update({f"{servo}_ch": channel, f"{servo}_zero": 1500.0, f"{servo}_us_deg": 10.0})
    return found


def everyone_at(t_us, pulse_us):
    return [(t_us, CHANNELS[servo], pulse_us) for servo in SERVOS]


def test_no_pulse_before_a_servos_first_write():
    trace = PulseTrace([(100, CHANNELS["elbow"], 1600.0)], settings())
    assert trace.at("elbow", 99) is None
    assert trace.pulses_at(99) == {}
    assert trace.angles_at(99) == {}


def test_a_write_is_in_force_exactly_at_its_time():
    trace = PulseTrace([(100, CHANNELS["elbow"], 1600.0), (200, CHANNELS["elbow"], 1700.0)], settings())
    assert trace.at("elbow", 100) == 1600.0
    assert trace.at("elbow", 200) == 1700.0


def test_between_writes_the_earlier_pulse_holds():
    trace = PulseTrace([(100, CHANNELS["elbow"], 1600.0), (200, CHANNELS["elbow"], 1700.0)], settings())
    assert trace.at("elbow", 199) == 1600.0
    assert trace.at("elbow", 10**9) == 1700.0


def test_of_writes_at_the_same_time_the_last_one_holds():
    trace = PulseTrace([(100, CHANNELS["grip"], 1600.0), (100, CHANNELS["grip"], 1650.0)], settings())
    assert trace.at("grip", 100) == 1650.0


def test_each_servo_follows_only_its_own_channel():
    rows = [(100, CHANNELS["base"], 1600.0), (150, CHANNELS["shoulder"], 1400.0),
            (200, CHANNELS["base"], 1700.0)]
    trace = PulseTrace(rows, settings())
    assert trace.pulses_at(160) == {"base": 1600.0, "shoulder": 1400.0}
    assert trace.pulses_at(200, servos=("shoulder",)) == {"shoulder": 1400.0}
    assert trace.angles_at(200) == {"base": 20.0, "shoulder": -10.0}


def test_writes_on_a_channel_no_servo_uses_are_ignored():
    rows = [(100, CHANNELS["base"], 1600.0), (300, UNUSED_CHANNEL, 1234.0)]
    trace = PulseTrace(rows, settings())
    assert trace.pulses_at(400) == {"base": 1600.0}
    assert trace.last_change() == 100
    assert all(trace.changes_between(servo, 0, 400) == ([(100, 1600.0)] if servo == "base" else [])
               for servo in SERVOS)


def test_changes_between_leaves_out_the_start_and_keeps_the_end():
    rows = [(t, CHANNELS["wrist"], 1500.0 + t) for t in (100, 200, 300)]
    trace = PulseTrace(rows, settings())
    assert trace.changes_between("wrist", 100, 300) == [(200, 1700.0), (300, 1800.0)]
    assert trace.changes_between("wrist", 300, 10**9) == []


def test_last_change_is_the_latest_write_of_any_servo():
    rows = [(100, CHANNELS["base"], 1600.0), (250, CHANNELS["grip"], 1600.0), (250, UNUSED_CHANNEL, 1.0)]
    assert PulseTrace(rows, settings()).last_change() == 250
    assert PulseTrace([], settings()).last_change() is None


def test_rows_out_of_time_order_are_refused():
    rows = [(200, CHANNELS["base"], 1600.0), (100, CHANNELS["grip"], 1600.0)]
    with pytest.raises(ValueError, match="out of time order"):
        PulseTrace(rows, settings())


def test_angles_over_time_start_with_the_first_whole_pose():
    rows = [(50, CHANNELS["base"], 1510.0)] + everyone_at(100, 1500.0) + [(200, CHANNELS["elbow"], 1600.0)]
    times, history = PulseTrace(rows, settings()).angles_over_time()
    assert times == [100, 200]
    assert history["base"] == [0.0, 0.0]
    assert history["elbow"] == [0.0, 10.0]
    assert set(history) == set(SERVOS)


def test_angles_over_time_make_one_sample_of_writes_at_the_same_time():
    rows = everyone_at(100, 1500.0) + [(200, CHANNELS["roll"], 1600.0), (200, CHANNELS["grip"], 1400.0),
                                       (200, UNUSED_CHANNEL, 1.0), (300, UNUSED_CHANNEL, 1.0)]
    times, history = PulseTrace(rows, settings()).angles_over_time()
    assert times == [100, 200]
    assert history["roll"] == [0.0, 10.0]
    assert history["grip"] == [0.0, -10.0]


def test_read_trace_gives_typed_rows_in_file_order():
    text = "t_us,channel,pulse_us\n5139,0,1498.16\n5325,1,0\n5325,15,2400.5\n"
    rows = read_trace(io.StringIO(text))
    assert rows == [(5139, 0, 1498.16), (5325, 1, 0.0), (5325, 15, 2400.5)]
    assert [tuple(type(value) for value in row) for row in rows] == [(int, int, float)] * 3


def test_read_trace_takes_lines_without_their_newlines():
    # the simulator harness passes the finished lines of a file still being written
    assert read_trace(["t_us,channel,pulse_us", "7,3,1500"]) == [(7, 3, 1500.0)]


def test_read_trace_finds_the_columns_by_the_header():
    assert read_trace(["pulse_us,t_us,channel", "1500,7,3"]) == [(7, 3, 1500.0)]


def test_read_trace_of_a_header_alone_or_nothing_is_empty():
    assert read_trace(["t_us,channel,pulse_us"]) == []
    assert read_trace([]) == []
