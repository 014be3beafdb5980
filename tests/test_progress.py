"""The progress bar measures route progress (arc length), estimates the time left and ends at 100 % on arrival."""

import io

from taxitest.progress import ProgressBar


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def _last(stream: io.StringIO) -> str:
    return stream.getvalue().split("\r")[-1]


def test_progress_is_arc_length_with_an_eta():
    stream, clock = io.StringIO(), Clock()
    bar = ProgressBar(400.0, "run 3/11 klaf", stream=stream, clock=clock)
    clock.now = 10.0
    bar(t=50.0, s=100.0)  # a quarter of the route in 10 s of wall time: 30 s left
    line = _last(stream)
    assert line.startswith("run 3/11 klaf [") and " 25.0%" in line and "ETA 0:30" in line and "t =    50.0 s" in line


def test_arrival_shows_100_percent_and_a_stop_shows_where_it_stopped():
    stream, clock = io.StringIO(), Clock()
    bar = ProgressBar(400.0, "a", stream=stream, clock=clock)
    clock.now = 1.0
    bar(t=200.0, s=397.0)  # within the goal tolerance, short of the end
    bar.finish(arrived=True)
    assert "100.0%" in _last(stream) and "arrived" in _last(stream) and stream.getvalue().endswith("\n")
    stream = io.StringIO()
    bar = ProgressBar(400.0, "b", stream=stream, clock=clock)
    clock.now = 2.0
    bar(t=80.0, s=276.0)
    bar.finish(arrived=False)
    assert " 69.0%" in _last(stream) and "stopped" in _last(stream)


def test_updates_are_throttled_and_nan_keeps_the_last_value():
    stream, clock = io.StringIO(), Clock()
    bar = ProgressBar(100.0, "c", stream=stream, clock=clock)
    clock.now = 1.0
    bar(1.0, 10.0)
    bar(1.1, 20.0)  # same instant: not drawn
    assert stream.getvalue().count("\r") == 1
    clock.now = 2.0
    bar(1.2, float("nan"))
    assert " 20.0%" in _last(stream)


def test_not_on_a_terminal_means_no_bar():
    assert not ProgressBar.wanted(io.StringIO())
