"""monofit.studies.batch: the result table (append, resume, a row cut by an interruption, another
study's table) and batches run here (no cluster; the cluster is in test_calibration)."""
import pytest

from monofit.cli import main
from monofit.errors import InputError
from monofit.studies.batch import ResultTable, Task, format_cell, run_batch

COLUMNS = ("index", "seed", "status", "value")


def square(index, seed):
    """A task: importable, deterministic."""
    return {"index": index, "seed": seed, "status": "ok", "value": float(index) ** 2 + 0.1}


def test_format_cell():
    assert format_cell(None) == ""
    assert format_cell(True) == "true" and format_cell(False) == "false"
    assert format_cell(0.1) == "0.1" and float(format_cell(1 / 3)) == 1 / 3
    assert format_cell(7) == "7" and format_cell("a") == "a"


def test_table_appends_and_reads_back(tmp_path):
    path = tmp_path / "t.csv"
    table = ResultTable(path, COLUMNS)
    assert path.read_text() == "index,seed,status,value\n"
    table.append({"index": 0, "seed": 5, "status": "ok", "value": 1 / 3})
    table.append({"index": 1, "seed": 6, "status": "failed"})
    again = ResultTable(path, COLUMNS)
    assert again.rows == table.rows
    assert again.done() == {("0", "5"), ("1", "6")}
    assert float(again.rows[0]["value"]) == 1 / 3 and again.rows[1]["value"] == ""
    with pytest.raises(ValueError, match="columns the table does not"):
        table.append({"index": 2, "seed": 7, "other": 1})


def test_partial_last_line_is_dropped(tmp_path, caplog):
    path = tmp_path / "t.csv"
    table = ResultTable(path, COLUMNS)
    table.append({"index": 0, "seed": 5, "status": "ok", "value": 1.0})
    with open(path, "a", encoding="utf-8") as stream:
        stream.write("1,6,ok,2.")  # the process died in the middle of the row
    again = ResultTable(path, COLUMNS)
    assert again.done() == {("0", "5")}
    assert "partial last line" in caplog.text
    assert path.read_text().endswith("1.0\n")
    again.append({"index": 1, "seed": 6, "status": "ok", "value": 2.0})
    assert ResultTable(path, COLUMNS).done() == {("0", "5"), ("1", "6")}


def test_table_of_another_study_is_refused(tmp_path):
    path = tmp_path / "t.csv"
    ResultTable(path, COLUMNS)
    with pytest.raises(InputError, match="another study"):
        ResultTable(path, COLUMNS + ("extra",))


def test_run_batch_here_skips_finished_tasks(tmp_path):
    table = ResultTable(tmp_path / "t.csv", COLUMNS)
    tasks = [Task({"index": i, "seed": 10 + i}, (i, 10 + i)) for i in range(3)]
    seen = []
    first = run_batch(square, tasks[:2], table, progress=lambda n, total, row: seen.append(n))
    assert (first.n_done, first.n_skipped, seen) == (2, 0, [1, 2])
    second = run_batch(square, tasks, table)
    assert (second.n_done, second.n_skipped, second.n_failed) == (1, 2, 0)
    assert [row["index"] for row in table.rows] == ["0", "1", "2"]


def test_calibrate_bad_options_exit_2(tmp_path, capsys):
    scene = tmp_path / "s.toml"
    scene.write_text('name = "s"\n', encoding="utf-8")
    assert main(["calibrate", str(scene), "--n", "2", "--out", str(tmp_path / "o")]) == 2
    assert "s.toml" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["calibrate", str(scene), "--n", "0"])
    assert info.value.code == 2
