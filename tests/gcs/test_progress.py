"""`gcs.progress.ProgressBar`: one live line on a real terminal (a pty), 10 % lines elsewhere."""

import io
import os
import re
import select
import time
import tty

import pytest

from gcs.progress import BYTES, SECONDS, ProgressBar

pytestmark = pytest.mark.timeout(20)


class Clock:
    """A wall clock the test moves by hand."""

    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


def test_not_a_terminal_gets_a_line_at_every_further_ten_percent():
    out, clock = io.StringIO(), Clock()
    bar = ProgressBar("download", BYTES, stream=out, clock=clock)
    assert not bar.live
    for done in range(0, 100001, 2500):  # 41 updates, 1 s apart
        bar.update(done, 100000)
        clock.now += 1.0
    bar.close()
    lines = out.getvalue().splitlines()
    assert [int(re.match(r"download: (\d+) %", x).group(1)) for x in lines] == list(range(0, 101, 10))
    assert lines[-1] == "download: 100 % (100000/100000 B, 2.5 kB/s)"
    assert "\r" not in out.getvalue()


def _on_a_terminal(updates, clock_steps):
    """What a bar writes to a real terminal (a pty) for `updates` of 200 kB, the clock
    moved by `clock_steps` before each."""
    master, slave = os.openpty()
    tty.setraw(slave)  # bytes as written: no newline translation
    stream = os.fdopen(slave, "w")
    try:
        clock = Clock()
        bar = ProgressBar("download", BYTES, stream=stream, clock=clock)
        assert bar.live
        for done, step in zip(updates, clock_steps):
            clock.now += step
            bar.update(done, 200000)
        bar.close()
        return _read_until(master, b"\n")
    finally:
        stream.close()
        os.close(master)


def test_a_terminal_gets_one_line_redrawn_in_place_with_bar_percent_bytes_and_rate():
    # 50 000 comes within the redraw interval (not drawn); 100 % is drawn at once
    text = _on_a_terminal([0, 50000, 100000, 200000], [0.0, 0.0625, 0.0625, 0.0625])
    frames = text.split("\r")[1:]
    assert len(frames) == 3
    assert text.endswith("\n") and text.count("\n") == 1  # one line, ended once
    assert re.search(r"\[-+\]   0 %  0\.0/200\.0 kB  0\.0 kB/s", frames[0]), frames[0]
    assert re.search(r"\[#+-+\]  50 %  100\.0/200\.0 kB  800\.0 kB/s", frames[1]), frames[1]
    assert re.search(r"\[#+\] 100 %  200\.0/200\.0 kB  1066\.7 kB/s", frames[2]), frames[2]
    assert all(f.rstrip("\n").endswith("\x1b[K") for f in frames)
    bars = [re.search(r"\[([#-]+)\]", f).group(1) for f in frames]
    assert len({len(b) for b in bars}) == 1 and abs(2 * bars[1].count("#") - len(bars[1])) <= 1


def test_closing_a_terminal_bar_draws_its_last_state_first():
    text = _on_a_terminal([0, 150000], [0.0, 0.0625])  # the second update is not drawn at once
    frames = text.split("\r")[1:]
    assert len(frames) == 2 and " 75 %  150.0/200.0 kB" in frames[1] and text.endswith("\x1b[K\n")


def _read_until(fd, end, timeout=5.0):
    """What the pty's other end wrote, up to and including `end` (reads may return parts)."""
    data = b""
    deadline = time.monotonic() + timeout
    while not data.endswith(end):
        left = deadline - time.monotonic()
        assert left > 0, f"only {data!r} arrived"
        if select.select([fd], [], [], left)[0]:
            data += os.read(fd, 65536)
    return data.decode()


def test_seconds_show_the_vehicle_clock_and_its_speed_up():
    out, clock = io.StringIO(), Clock()
    bar = ProgressBar("excitation", SECONDS, stream=out, clock=clock)
    bar.update(0.0, 20.0)
    clock.now += 1.0
    bar.update(10.0, 20.0)
    assert out.getvalue().splitlines()[-1] == "excitation: 50 % (10/20 s, x10.0)"


def test_zero_total_counts_as_done():
    out = io.StringIO()
    with ProgressBar("download", stream=out, clock=Clock()) as bar:
        bar(0, 0)
    assert out.getvalue() == "download: 100 % (0/0 B, 0.0 kB/s)\n"
