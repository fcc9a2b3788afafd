import numpy as np
import pytest
from baroinv.baroreflex.data.recording import (
    Recording,
    RecordingError,
    read_recording_csv,
    write_recording_csv,
)

GOOD_ROWS = "\n".join(f"{0.2 * i:.1f},{80 + i % 3}" for i in range(20))


def write(tmp_path, text, name="rec.csv"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "text, expected",
    [
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.4,nan"), r"row 4: column H is nan"),
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.1,82"), r"row 4: decreasing time"),
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.2,82"), r"row 4: duplicate time"),
        ("t,P\n" + GOOD_ROWS, r"row 1: missing required column 'H'"),
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.4,abc"), r"row 4: column H: 'abc' is not"),
        ("", r"file is empty"),
        ("t,H\n" + "\n".join(f"{0.2 * i:.1f},1.3" for i in range(20)), r"looks like Hz"),
        ("t,H\n0,80\n0.2,81\n", r"too few samples"),
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.4,"), r"row 4: column H: 'an empty field'"),
        ("t,H\n" + GOOD_ROWS.replace("0.4,82", "0.4,820"), r"row 4: H=820 bpm is outside"),
    ],
    ids=["nan", "non-monotonic", "duplicate", "missing-H", "text", "empty", "hz", "short",
         "blank-field", "implausible"],
)
def test_bad_input_gives_one_line_error_naming_file_and_row(tmp_path, text, expected):
    path = write(tmp_path, text)
    with pytest.raises(RecordingError, match=expected) as info:
        read_recording_csv(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message


def test_round_trip_and_extra_columns_ignored(tmp_path):
    path = write(tmp_path, "t,H,extra,P\n" + "\n".join(
        f"{0.2 * i:.1f},{80 + i % 3},x,{90 + i}" for i in range(20)))
    rec = read_recording_csv(path)
    assert rec.name == "rec" and rec.P is not None and rec.Psp is None
    out = tmp_path / "out.csv"
    write_recording_csv(rec, out)
    again = read_recording_csv(out)
    np.testing.assert_array_equal(again.t, rec.t)
    np.testing.assert_array_equal(again.H, rec.H)
    np.testing.assert_array_equal(again.P, rec.P)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_missing_file():
    with pytest.raises(RecordingError, match="file not found"):
        read_recording_csv("/nonexistent/x.csv")


def test_constructor_validates_too():
    with pytest.raises(RecordingError, match="strictly increasing"):
        Recording(np.r_[0.0, 1.0, 1.0] .repeat(4), np.full(12, 70.0))


def _error(tmp_path, text, name="r.csv"):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(RecordingError) as info:
        read_recording_csv(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    return message


def test_row_numbers_are_file_lines_after_blank_lines(tmp_path):
    rows = [f"{0.2 * i:.1f},80" for i in range(400)]
    rows[302] = "60.4,abc"  # line 1 header, 2-3 blank, rows 0-99 on 4-103, 104 blank
    text = "t,H\n\n\n" + "\n".join(rows[:100]) + "\n\n" + "\n".join(rows[100:]) + "\n"
    assert "row 307: column H: 'abc'" in _error(tmp_path, text)
    rows[302] = "1.0,80"  # decreasing t, found by validation after parsing
    text = "t,H\n\n\n" + "\n".join(rows[:100]) + "\n\n" + "\n".join(rows[100:]) + "\n"
    assert "row 307: decreasing time" in _error(tmp_path, text)


def test_extra_fields_and_duplicated_columns_are_refused(tmp_path):
    assert "row 4: has 3 fields, the header has 2" in _error(
        tmp_path, "t,H\n" + GOOD_ROWS.replace("0.4,82", "0.4,82,7"))
    assert "row 1: column(s) H appear more than once" in _error(
        tmp_path, "t,H,H\n" + GOOD_ROWS.replace("\n", ",90\n"))


def test_a_field_over_the_csv_limit_is_one_line(tmp_path):
    assert "not a readable CSV" in _error(tmp_path, "t,H\n0,\"" + "8" * 200_000 + "\"\n")


def test_non_regular_files_are_refused_without_blocking(tmp_path):
    import os

    link = tmp_path / "zero.csv"
    link.symlink_to("/dev/zero")
    fifo = tmp_path / "fifo.csv"
    os.mkfifo(fifo)
    for path in (link, fifo):
        with pytest.raises(RecordingError, match="not a regular file"):
            read_recording_csv(path)
    with pytest.raises(RecordingError, match="is a folder"):
        read_recording_csv(tmp_path)


def test_written_files_follow_the_umask(tmp_path):
    import os

    rec = read_recording_csv(write(tmp_path, "t,H\n" + GOOD_ROWS))
    old = os.umask(0o027)
    try:
        write_recording_csv(rec, tmp_path / "out.csv")
    finally:
        os.umask(old)
    assert (tmp_path / "out.csv").stat().st_mode & 0o777 == 0o640


def test_a_newline_inside_a_quoted_field_stays_out_of_the_one_line_message(tmp_path):
    message = _error(tmp_path, '\n"""\n\n0.0\n')  # found by the property suite
    assert "missing required column 't'" in message and "\\n" in message
