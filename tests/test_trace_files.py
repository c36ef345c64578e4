"""Bad trace files of every kind: a TraceError naming the file and the line."""

import os

import pytest

from teleop_sim.link import TraceError, load_trace, make_link, trace_from_array

BAD_TRACES = [  # (file bytes, line, what the message says)
    (b"", None, "empty trace"),
    (b"\n", 1, "invalid empty line"),
    (b"1\n\n2\n", 2, "invalid empty line"),
    (b"1\n   \n", 2, "invalid empty line"),
    (b"3\n2\n", 2, "timestamp 2 is smaller than the previous one \\(3\\)"),
    (b"5\n7\n7\n6\n", 4, "smaller than the previous one \\(7\\)"),
    (b"0\n0\n", 2, "last timestamp is 0"),
    (b"0\n", 1, "last timestamp is 0"),
    (b"-1\n4\n", 1, "non-negative integer millisecond, got '-1'"),
    (b"1\n2.5\n", 2, "got '2.5'"),
    (b"1\nabc\n", 2, "got 'abc'"),
    (b"1\n+3\n", 2, "got '\\+3'"),
    (b"1\n1_000\n", 2, "got '1_000'"),
    (b"1\n 2\n", 2, "got ' 2'"),
    (b"1\n2 3\n", 2, "got '2 3'"),
    (b"99999999999999999999\n", 1, "larger than the maximum"),
    (b"1\n2\n\xff\xfe\n", 3, "not UTF-8"),
    (b"1\n\x00\x01\x02\n", 2, "NUL byte"),
    (bytes(range(256)), 2, "not a text trace \\(byte 0x80 at offset 128 is not UTF-8\\)"),
]


@pytest.mark.parametrize("data,line,msg", BAD_TRACES, ids=[f"bad{i}" for i in range(len(BAD_TRACES))])
def test_bad_trace_file_names_file_and_line(tmp_path, data, line, msg):
    path = tmp_path / "bad.up"
    path.write_bytes(data)
    where = f"{path}:{line}: " if line is not None else f"{path}: "
    with pytest.raises(TraceError, match=msg) as info:
        load_trace(str(path))
    assert str(info.value).startswith(where)
    assert "\n" not in str(info.value)


def test_crlf_file(tmp_path):
    path = tmp_path / "win.up"
    path.write_bytes(b"1\r\n4\r\n4\r\n")
    assert load_trace(str(path)).opportunities_ms.tolist() == [1, 4, 4]


def test_directory_and_unreadable_trace(tmp_path):
    with pytest.raises(TraceError, match="is a directory, expected a mahimahi trace file"):
        load_trace(str(tmp_path))
    with pytest.raises(TraceError, match="is a directory"):
        make_link("trace", trace=str(tmp_path))
    path = tmp_path / "locked.up"
    path.write_text("1\n")
    os.chmod(path, 0)
    try:
        if os.access(path, os.R_OK):  # root reads anything
            pytest.skip("running as root: permissions are not enforced")
        with pytest.raises(TraceError, match=f"cannot read trace file {path}"):
            load_trace(str(path))
    finally:
        os.chmod(path, 0o644)


def test_trace_from_array_refuses_negative():
    with pytest.raises(TraceError, match="<array>:1: expected a non-negative integer millisecond, got '-2'"):
        trace_from_array([-2, 5])
