"""Output names and places: the slug of a label, targets kept inside their folder, the lock
of a fit folder, atomic writes that name the file asked for."""
import subprocess
import sys
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from monofit.errors import InputError
from monofit.formats.files import LOCK_FILE, folder_lock, write_text
from monofit.formats.paths import MAX_SLUG_LENGTH, output_path, slug


@pytest.mark.parametrize(("name", "expected"), [
    ("silica-isolated", "silica-isolated"),
    ("../../x", "x"),
    ("/abs/olute", "abs-olute"),
    ("a/b", "a-b"),
    ("a\\b", "a-b"),
    ("..", "scene-" + slug("..")[-8:]),
    (".hidden", "hidden"),
    ("run 3: K_N = 1e3", "run-3-K_N-1e3"),
    ("\u00e9tude", "\u00e9tude"),
    ("e\u0301tude", "\u00e9tude"),  # NFC
])
def test_slug_examples(name, expected):
    assert slug(name) == expected


def test_long_names_are_cut_and_stay_distinct():
    a, b = "x" * 200 + "a", "x" * 200 + "b"
    assert len(slug(a)) == MAX_SLUG_LENGTH and len(slug(b)) == MAX_SLUG_LENGTH
    assert slug(a) != slug(b)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.text(max_size=300))
def test_every_slug_is_one_safe_component(name):
    name_slug = slug(name)
    assert name_slug and len(name_slug) <= MAX_SLUG_LENGTH
    assert "/" not in name_slug and "\\" not in name_slug and "\0" not in name_slug
    assert not name_slug.startswith((".", "-"))
    assert slug(name) == name_slug  # deterministic


def test_output_path_inside(tmp_path):
    assert output_path(tmp_path, "a.csv") == tmp_path / "a.csv"
    assert output_path(tmp_path / "not-yet", "a.csv") == tmp_path / "not-yet" / "a.csv"


@pytest.mark.parametrize("name", ["..", ".", "", "../x", "a/b", "/etc/passwd", "a\\b"])
def test_output_path_refuses_what_is_not_one_component(tmp_path, name):
    with pytest.raises(InputError, match="outside the output folder") as info:
        output_path(tmp_path, name, what=f"name = {name!r}")
    assert f"name = {name!r}" in str(info.value) and str(tmp_path) in str(info.value)


def test_output_path_refuses_a_link_out_of_the_folder(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "out" / "x").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputError, match=r"out/x is outside the output folder .*out"):
        output_path(tmp_path / "out", "x")


def test_atomic_write_into_a_missing_folder_names_the_file(tmp_path):
    target = tmp_path / "missing" / "dir" / "x.txt"
    with pytest.raises(FileNotFoundError) as info:
        write_text(target, "text")
    assert info.value.filename == str(target)
    assert ".tmp" not in str(info.value) and "no folder" in str(info.value)


# --------------------------------------------------------------------------- the lock


def test_a_held_lock_refuses_a_second_holder_at_once(tmp_path):
    with folder_lock(tmp_path / "fit", "fit"):
        clock = time.perf_counter()
        with (pytest.raises(InputError, match="another fit holds it"),
              folder_lock(tmp_path / "fit", "fit")):
            pass  # pragma: no cover
        assert time.perf_counter() - clock < 1.0
    with folder_lock(tmp_path / "fit", "fit"):  # released: free again
        pass
    assert not (tmp_path / "fit" / LOCK_FILE).exists()


def test_a_lock_held_by_another_process(tmp_path):
    folder = tmp_path / "fit"
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys, time\n"
         "from monofit.formats.files import folder_lock\n"
         f"with folder_lock({str(folder)!r}, 'fit'):\n"
         "    print('held', flush=True)\n"
         "    sys.stdin.readline()\n"],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(InputError, match="another fit holds it"), folder_lock(folder, "fit"):
            pass  # pragma: no cover
    finally:
        holder.communicate("\n", timeout=30)
    assert holder.returncode == 0
    with folder_lock(folder, "fit"):
        pass


def test_code_digest_ignores_docstrings_and_comments(tmp_path, monkeypatch):
    from monofit.formats import result

    source = tmp_path / "m.py"
    source.write_text('"""One."""\nx = 1  # a\n\ndef f():\n    """Doc."""\n    return x\n')
    before = result._code_without_docstrings(source)
    source.write_text('"""Two, reworded."""\nx = 1  # b\n\n\ndef f():\n    """Other."""\n'
                      '    return x\n')
    assert result._code_without_docstrings(source) == before
    source.write_text('"""Two."""\nx = 2\n\ndef f():\n    return x\n')
    assert result._code_without_docstrings(source) != before


def test_code_digest_is_made_once_a_process(monkeypatch):
    """The digest of the code a process runs: read and parsed at its first call only (a
    report job asks for it at every check of a stored fit)."""
    from monofit.formats import result

    result.code_digest.cache_clear()
    first = result.code_digest()
    assert len(first) == 64 and int(first, 16) >= 0

    def no_second_reading(path):
        raise AssertionError(f"{path} read again")

    monkeypatch.setattr(result, "_code_without_docstrings", no_second_reading)
    assert result.code_digest() == first
    result.code_digest.cache_clear()
    with pytest.raises(AssertionError, match="read again"):
        result.code_digest()
    monkeypatch.undo()
    assert result.code_digest() == first
