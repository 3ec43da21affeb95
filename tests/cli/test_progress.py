"""Progress bars draw on a terminal only; a log file gets one line per stage instead."""

from __future__ import annotations

import io
import logging
import re

import pytest

from fastsegm import progress
from fastsegm.cli import main
from fastsegm.progress import on_terminal, tqdm, wanted


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture(autouse=True)
def progress_on(monkeypatch, caplog):
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    caplog.set_level(logging.INFO, logger="fastsegm.progress")


def stage_lines(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "fastsegm.progress"]


def test_on_a_terminal_the_bar_draws_and_logs_nothing(caplog):
    stream = Terminal()
    for _ in tqdm(range(3), desc="stage", file=stream):
        pass
    assert "stage" in stream.getvalue() and "3/3" in stream.getvalue()
    assert stage_lines(caplog) == []


def test_in_a_log_file_nothing_is_drawn_and_a_stage_logs_one_line(caplog):
    stream = io.StringIO()
    assert not on_terminal(stream)
    for _ in tqdm(range(5), desc="extract", unit="img", file=stream):
        pass
    bar = tqdm(total=10, initial=4, desc="pretrain tiny_c4", unit="step", file=stream)
    bar.update(6)
    bar.close()
    bar.close()  # closing twice logs once
    assert stream.getvalue() == ""
    lines = stage_lines(caplog)
    assert len(lines) == 2
    assert re.fullmatch(r"extract: 5 img in \d+\.\d s( \(\S+ img/s\))?", lines[0])
    assert re.fullmatch(r"pretrain tiny_c4: 10 step in \d+\.\d s( \(\S+ step/s\))?, resumed at 4", lines[1])


def test_an_unfinished_stage_says_how_far_it_got(caplog):
    bar = tqdm(total=8, desc="finetune full", unit="step", file=io.StringIO())
    bar.update(3)
    bar.close()
    assert stage_lines(caplog)[0].startswith("finetune full: 3/8 step in ")


def test_transient_bars_log_nothing_unless_marked_a_stage(caplog):
    for _ in tqdm(range(3), desc="kernel blocks", leave=False, file=io.StringIO()):
        pass
    assert stage_lines(caplog) == []
    with tqdm(total=2, desc="predict", leave=False, stage=True, file=io.StringIO()) as bar:
        bar.update(2)
    assert [line.split(" in ")[0] for line in stage_lines(caplog)] == ["predict: 2 it"]


def test_disabled_bars_and_tqdm_disable_draw_and_log_nothing(caplog, monkeypatch):
    stream = Terminal()
    for _ in tqdm(range(3), desc="off", disable=True, file=stream):
        pass
    monkeypatch.setenv("TQDM_DISABLE", "1")
    for _ in tqdm(range(3), desc="env", file=stream):
        pass
    assert stream.getvalue() == "" and stage_lines(caplog) == []
    assert not wanted(None)


def test_a_loop_left_early_still_logs_its_stage(caplog):
    for index in tqdm(iter(range(10)), desc="stream", file=io.StringIO()):
        if index == 2:
            break
    assert stage_lines(caplog)[0].startswith("stream: 3 it in ")


def test_a_step_writing_to_a_log_file_has_stage_lines_and_no_bar(tmp_path, capsys, caplog, monkeypatch):
    # stderr as in a Snakemake or SLURM log (pytest's capture is no terminal either; -s would be).
    monkeypatch.setattr(progress, "on_terminal", lambda stream=None: False)
    assert main(["synth", "--scale", "micro", "--only", "synth_feature", "--out", str(tmp_path)]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "it/s" not in err and "%|" not in err
    assert any(line.startswith("synth_feature: ") for line in stage_lines(caplog))


def test_quiet_keeps_a_step_silent(tmp_path, capsys, caplog):
    assert main(["synth", "-q", "--scale", "micro", "--only", "synth_feature", "--out", str(tmp_path)]) == 0
    assert "\r" not in capsys.readouterr().err
    assert stage_lines(caplog) == []
