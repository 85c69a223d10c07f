"""``e2esus cache``: lists and clears e2esus's own files in a cache directory, nothing else."""

from e2esus.cli import main


def test_list_and_clear_touch_only_e2esus_files(tmp_path, capsys):
    ours = [tmp_path / "e2esus_0123456789abcdef.so", tmp_path / "e2esus_0123456789abcdef.so.sha256",
            tmp_path / "e2esus_fedcba9876543210.json"]
    for p in ours:
        p.write_bytes(b"x" * 1000)
    foreign = [tmp_path / "notes.txt", tmp_path / "libother.so"]
    for p in foreign:
        p.write_text("keep")
    assert main(["cache", "--dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "1 libraries, 3 files" in out and "e2esus_0123456789abcdef.so" in out and "libother" not in out
    assert main(["cache", "--dir", str(tmp_path), "--clear"]) == 0
    assert "removed 3 files" in capsys.readouterr().out
    assert not any(p.exists() for p in ours) and all(p.exists() for p in foreign)


def test_a_missing_directory_is_a_one_line_error(tmp_path, capsys):
    assert main(["cache", "--dir", str(tmp_path / "nowhere")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--dir" in err and "nowhere" in err
