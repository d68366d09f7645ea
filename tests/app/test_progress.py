import io

from ncf.app.progress import Progress


class Log(io.StringIO):
    def isatty(self) -> bool:
        return False


def test_without_a_terminal_progress_is_plain_lines_every_ten_percent():
    log = Log()
    with Progress("train", "step", 50, stream=log, quiet_seconds=0) as bar:
        for step in range(1, 51):
            bar.update(step)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("train: 1/50 step (2 %)")
    assert lines[-1].startswith("train: 50/50 step (100 %)")
    assert 10 <= len(lines) <= 12  # one per 10 %, no duplicate at the end
    assert all("\r" not in line for line in lines)


def test_short_jobs_stay_quiet_and_other_ranks_never_print(monkeypatch):
    log = Log()
    with Progress("estimate", "image", 5, stream=log) as bar:
        for done in range(1, 6):
            bar.update(done)
    assert log.getvalue() == ""
    monkeypatch.setenv("RANK", "1")
    with Progress("train", "step", 5, stream=log, quiet_seconds=0) as bar:
        bar.update(5)
    assert log.getvalue() == ""


def test_an_unknown_total_prints_every_hundred():
    log = Log()
    with Progress("evaluate", "img", stream=log, quiet_seconds=0) as bar:
        for done in range(1, 351):
            bar.update(done)
    lines = log.getvalue().splitlines()
    assert [line.split()[1] for line in lines] == ["1", "100", "200", "300", "350"]


def test_a_training_step_names_its_methods_own_loss_terms():
    from ncf.methods.registry import LOSS_TERMS, METHOD_NAMES
    from ncf.training.loop import StepLog

    assert set(LOSS_TERMS) == set(METHOD_NAMES)
    log = Log()
    with Progress("train", "step", 1, stream=log, quiet_seconds=0) as bar:
        bar.step(StepLog(1, 3.5, 2.25, 1.25, 0.1), LOSS_TERMS["detector"])
    assert "loss 3.5000 (heatmap 2.2500, box 1.2500)" in log.getvalue()
