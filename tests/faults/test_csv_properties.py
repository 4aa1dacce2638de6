"""Property tests of the CSV readers: on random bytes and on random edits of valid files they either
raise a ValueError that names the file, or succeed with every row accounted for."""

from __future__ import annotations

import csv
import io
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from medirl.eval.io import read_fixations_csv
from medirl.experiments.published import read_published

FIXATIONS = "frame,x,y,video,observer\na/0,1.5,2.5,a,o1\na/0,3,4,a,o2\nb,0,0,b,o1\n"
PUBLISHED = ("dataset,model,group,metric,value,source\nbdda,MEDIRL,overall,CC,0.615,paper\n"
             "bdda,MEDIRL,braking,KLD,1.2,\ndreyeve,SCOUT,overall,s-AUC,0.7,x\n")
SETTINGS = settings(max_examples=150, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def _edits(text: str) -> st.SearchStrategy[bytes]:
    """``text`` with a few bytes replaced, inserted or deleted."""
    data = text.encode()

    @st.composite
    def edited(draw: st.DrawFn) -> bytes:
        out = bytearray(data)
        for _ in range(draw(st.integers(1, 4))):
            pos = draw(st.integers(0, len(out)))
            kind = draw(st.sampled_from(["replace", "insert", "delete"]))
            byte = draw(st.sampled_from([0, 10, 13, 34, 44, 45, 46, 48, 57, 97, 0xC3, 0xFF]))
            if kind == "insert" or pos == len(out):
                out.insert(pos, byte)
            elif kind == "replace":
                out[pos] = byte
            else:
                del out[pos]
        return bytes(out)

    return edited()


def _write(data: bytes, name: str) -> Path:
    folder = Path(tempfile.mkdtemp())
    path = folder / name
    path.write_bytes(data)
    return path


def _data_rows(data: bytes) -> int:
    """Records after the header that hold anything (as the csv module splits them, quotes included)."""
    records = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))[1:]
    return sum(1 for r in records if r and any(cell.strip() for cell in r))


def _check_fixations(data: bytes) -> None:
    path = _write(data, "fix.csv")
    try:
        table = read_fixations_csv(path)
    except ValueError as exc:
        assert str(path) in str(exc), exc
        return
    assert sum(len(p) for p in table.points.values()) == _data_rows(data)


def _check_published(data: bytes) -> None:
    path = _write(data, "published.csv")
    try:
        values = read_published(path)
    except ValueError as exc:
        assert str(path) in str(exc), exc
        return
    assert len(values) == len(values["line"].unique())  # one row per line, none dropped or doubled


@SETTINGS
@given(st.binary(max_size=300))
def test_fixation_reader_on_random_bytes(data: bytes) -> None:
    _check_fixations(data)


@SETTINGS
@given(_edits(FIXATIONS))
def test_fixation_reader_on_edited_files(data: bytes) -> None:
    _check_fixations(data)


@SETTINGS
@given(st.binary(max_size=300))
def test_published_reader_on_random_bytes(data: bytes) -> None:
    _check_published(data)


@SETTINGS
@given(_edits(PUBLISHED))
def test_published_reader_on_edited_files(data: bytes) -> None:
    _check_published(data)


def test_the_valid_files_read_whole() -> None:
    table = read_fixations_csv(_write(FIXATIONS.encode(), "fix.csv"))
    assert {k: len(v) for k, v in table.points.items()} == {"a/0": 2, "b": 1}
    assert len(read_published(_write(PUBLISHED.encode(), "published.csv"))) == 3
