"""Files written whole (runtime/files.py)."""

from ultrafine.runtime.files import write_text_atomic


def test_a_file_is_written_whole_over_the_old_one_and_no_temporary_is_left(tmp_path):
    path = tmp_path / "monitor_url.txt"
    path.write_text("old\n")
    write_text_atomic(path, "http://127.0.0.1:8000/ ✓\n")
    assert path.read_text(encoding="utf-8") == "http://127.0.0.1:8000/ ✓\n"
    assert [p.name for p in tmp_path.iterdir()] == ["monitor_url.txt"]
