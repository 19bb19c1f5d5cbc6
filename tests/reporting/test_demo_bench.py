"""The demo's before/after line (monofit.reporting.demo_bench); the timing itself is
replaced here (nothing asserts a timing)."""
import pytest

from monofit.reporting import demo_bench


def test_demo_line_says_before_after_and_the_target(monkeypatch):
    times = {True: 30.0, False: 12.0}
    calls = []
    monkeypatch.setattr(demo_bench, "demo_time",
                        lambda seed, before: calls.append((seed, before)) or times[before])
    line = demo_bench.demo_before_after(seed=3)
    assert calls == [(3, True), (3, False)]
    assert "before 30.00 s, after 12.00 s, speed-up 2.50x" in line
    assert "after / target 0.80 (met by 3.0 s)" in line


def test_a_failed_demo_is_an_error(monkeypatch):
    monkeypatch.setattr(demo_bench, "generate_reports", lambda *args, **options: ["failed"])
    with pytest.raises(RuntimeError, match="the demo failed"):
        demo_bench.demo_time(1, before=False)
