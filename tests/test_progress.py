"""vtg_gym.progress: a bar in a terminal, a few plain lines in a log."""

import io
import time

from vtg_gym.progress import progress_bar


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_a_log_gets_one_line_per_update_and_no_flood():
    log = io.StringIO()
    bar = progress_bar(1000, desc="train", unit="batch", stream=log)
    for i in range(1000):
        bar.set_postfix(loss=f"{i:.4f}")  # what the trainer and the episode loop do after every step
        bar.update(1)
    bar.close()
    text = log.getvalue()
    assert "\r" not in text
    lines = text.splitlines()
    assert 1 <= len(lines) <= 3 and "1000/1000" in lines[-1] and lines[-1].startswith("train")


def test_a_finished_run_ends_on_one_line_even_when_the_interval_passed_before_its_last_update(monkeypatch):
    import vtg_gym.progress as progress

    monkeypatch.setattr(progress, "LOG_INTERVAL_S", 0.0)  # every update may write: the interval always passed
    log = io.StringIO()
    bar = progress.progress_bar(3, desc="benchmark", unit="ep", stream=log)
    for outcome in ("success", "timeout", "success"):
        bar.update(1)
        bar.set_postfix(last=outcome)
    bar.close()
    lines = log.getvalue().splitlines()
    assert [line.split("|")[0].split()[-1] for line in lines] == ["0%", "33%", "67%", "100%"]
    assert lines[-1].endswith("last=success]")


def test_a_line_the_monitor_wrote_restarts_the_interval(monkeypatch):
    import vtg_gym.progress as progress

    monkeypatch.setattr(progress, "LOG_INTERVAL_S", 0.5)
    log = io.StringIO()
    bar = progress.progress_bar(10, desc="benchmark", unit="ep", stream=log)
    bar.update(1)
    time.sleep(0.6)
    bar.refresh()  # what tqdm's monitor thread does when maxinterval passed without a line
    bar.update(1)  # at once: the interval restarted with the monitor's line, so no second line
    lines = log.getvalue().splitlines()
    bar.close()
    assert len(lines) == 2 and "0/10" in lines[0] and "1/10" in lines[1], lines


def test_a_terminal_gets_the_redrawn_bar():
    tty = _Tty()
    bar = progress_bar(50, desc="collect", stream=tty, mininterval=0)
    for _ in range(50):
        bar.update(1)
    bar.close()
    assert tty.getvalue().count("\r") > 10
