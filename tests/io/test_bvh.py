"""BVH reading and writing: the grammar real files use, bit-identical round trips, and clear errors."""

import numpy as np
import pytest

from mocapshape.errors import BvhSyntaxError, InputNotFoundError, OutputError
from mocapshape.io import bvh_parse
from mocapshape.io.bvh import format_bvh, read_bvh, write_bvh
from mocapshape.io.bvh_parse import BvhWarning, parse_bvh

from conftest import FIXTURE_FILES, TINY_BVH, corpus_files


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal as float64 bit patterns (so -0.0 differs from 0.0 and NaN equals itself)."""
    return a.shape == b.shape and np.array_equal(
        np.ascontiguousarray(a).view(np.int64), np.ascontiguousarray(b).view(np.int64)
    )


def assert_same_motion(first, second):
    a, b = first.skeleton, second.skeleton
    assert a.joint_names == b.joint_names
    assert np.array_equal(a.parents, b.parents)
    assert same_bits(a.offsets, b.offsets)
    assert a.channels == b.channels
    assert a.end_sites == b.end_sites
    assert first.frame_time == second.frame_time
    assert same_bits(first.channel_values, second.channel_values)


@pytest.mark.parametrize("path", corpus_files())
def test_every_real_file_round_trips_bit_identically(path, tmp_path):
    notes = []
    motion = read_bvh(path, warnings=notes)
    out = tmp_path / "copy.bvh"
    write_bvh(motion, out)
    again = read_bvh(out)
    assert_same_motion(motion, again)
    assert motion.frame_count > 0 and motion.skeleton.joint_count > 0


@pytest.mark.parametrize("path", FIXTURE_FILES, ids=lambda p: p.name)
def test_fixtures_round_trip_and_writing_is_deterministic_and_idempotent(path, tmp_path):
    motion = read_bvh(path)
    text = format_bvh(motion)
    assert format_bvh(parse_bvh(text)) == text
    assert format_bvh(read_bvh(path)) == text
    assert_same_motion(motion, parse_bvh(text))


def test_written_text_is_canonical():
    text = format_bvh(parse_bvh(TINY_BVH.replace("End Site", "end site").replace("ROOT", "root")))
    assert "End Site" in text and "end site" not in text and "ROOT Hips" in text
    assert all(line == line.rstrip() for line in text.split("\n"))
    assert "Frame Time: 0.0333333\n" in text


def test_frame_time_keeps_full_precision():
    text = TINY_BVH.replace("Frame Time: 0.0333333", "Frame Time: .0083333")
    motion = parse_bvh(text)
    assert motion.frame_time == 0.0083333
    assert "Frame Time: 0.0083333\n" in format_bvh(motion)


def test_real_file_quirks_are_read():
    """CRLF, tabs, blank lines, lower-case keywords, odd floats, names with ':' and spaces, no final newline."""
    text = (
        TINY_BVH.replace("ROOT Hips", "root mixamorig:Hips")
        .replace("JOINT Chest", "joint Bip01 Spine")
        .replace("End Site", "End site")
        .replace("MOTION", "\nMOTION")
        .replace("\n", "\r\n")
        .replace("0 90 0 0 0 0 0 0 0", ".5 +3 1e-05 -0.000000 0 0 0 0 0")
        .rstrip()
    )
    motion = parse_bvh(text)
    assert motion.skeleton.joint_names == ("mixamorig:Hips", "Bip01 Spine")
    assert motion.frame_count == 3
    assert same_bits(motion.channel_values[0, :4], np.array([0.5, 3.0, 1e-05, -0.0]))
    assert same_bits(parse_bvh(format_bvh(motion)).channel_values, motion.channel_values)


def test_several_roots_and_joints_without_channels():
    second_root = "ROOT Prop\n{\n\tOFFSET 1 2 3\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n"
    text = TINY_BVH.replace("MOTION", second_root + "MOTION")
    motion = parse_bvh(text)
    assert motion.skeleton.joint_names == ("Hips", "Chest", "Prop")
    assert list(motion.skeleton.parents) == [-1, 0, -1]
    assert motion.skeleton.channels[2] == ()
    assert_same_motion(motion, parse_bvh(format_bvh(motion)))
    # The prop stands still at its offset; its End Site one unit above it.
    positions = motion.world_positions()
    np.testing.assert_allclose(positions[:, 2], [[1, 2, 3]] * 3)


def test_frames_count_disagreeing_with_rows_warns_or_refuses_in_strict_mode():
    text = TINY_BVH.replace("Frames: 3", "Frames: 5")
    notes = []
    motion = parse_bvh(text, source="x.bvh", warnings=notes)
    assert motion.frame_count == 3
    assert notes == ["x.bvh:17: 'Frames: 5' but 3 frame rows follow; read 3 frames"]
    with pytest.raises(BvhSyntaxError, match=r"^x\.bvh:17: 'Frames: 5' but 3 frame rows follow"):
        parse_bvh(text, source="x.bvh", strict=True)


def lines_replaced(number: int, *new_lines: str) -> str:
    """TINY_BVH with 1-based line ``number`` replaced by ``new_lines`` (none: deleted)."""
    lines = TINY_BVH.split("\n")
    return "\n".join(lines[: number - 1] + list(new_lines) + lines[number:])


MALFORMED = {  # name: (text, line, the whole message after "path:line: ")
    "short row": (
        lines_replaced(20, "1 90 0 10 0 0 5 0"),
        20,
        "frame row has 8 values, expected 9 (one per declared channel)",
    ),
    "long row": (
        lines_replaced(20, "1 90 0 10 0 0 5 0 0 7"),
        20,
        "frame row has 10 values, expected 9 (one per declared channel)",
    ),
    "wrapped row": (
        lines_replaced(20, "1 90 0 10", "0 0 5 0 0"),
        20,
        "frame row has 4 values, expected 9 (one per declared channel); it looks like one frame wrapped over two lines",
    ),
    "no MOTION": ("\n".join(TINY_BVH.split("\n")[:15]) + "\n", 15, "no MOTION section after the hierarchy"),
    "no Frame Time": (lines_replaced(18), 18, "expected 'Frame Time: seconds' after the Frames line"),
    "no Frames line": (lines_replaced(17), 17, "expected 'Frames: N' after MOTION"),
    "nan value": (lines_replaced(21, "2 90 0 20 nan 0 10 0 0"), 21, "non-finite value nan in channel 5 of frame 2"),
    "inf value": (lines_replaced(19, "0 90 0 0 0 0 0 0 -inf"), 19, "non-finite value -inf in channel 9 of frame 0"),
    "huge value": (
        lines_replaced(21, "2 90 0 20 0 0 10 0 -2e9"),
        21,
        "value -2000000000.0 in channel 9 of frame 2 is beyond the bound of 1e+09 in magnitude",
    ),
    "not a number": (lines_replaced(20, "1 90 0 10 0 0 5,0 0 0"), 20, "'5,0' is not a number"),
    "underscore number": (lines_replaced(20, "1 90 0 10 0 0 1_000 0 0"), 20, "'1_000' is not a number"),
    "control character": (
        lines_replaced(20, "1 90 0 10 0 \x07 0 5 0 0"),
        20,
        "control character b'\\x07' in the MOTION block",
    ),
    "NUL byte": (
        lines_replaced(20, "1 90 0 10 0\x00 0 5 0 0"),
        20,
        "binary data (NUL byte) in what should be a BVH text file",
    ),
    "unknown channel": (
        lines_replaced(9, "\t\tCHANNELS 3 Zrotation Xrotation Yrot"),
        9,
        "unknown channel 'Yrot'; expected one of Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation",
    ),
    "a keyword for a channel": (
        lines_replaced(9, "\t\tCHANNELS 4 Zrotation Xrotation Yrotation OFFSET"),
        9,
        "unknown channel 'OFFSET'; expected one of Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation"
        " (CHANNELS declares 4 but lists 3)",
    ),
    "channel count too high": (
        lines_replaced(9, "\t\tCHANNELS 4 Zrotation Xrotation Yrotation"),
        9,
        "CHANNELS declares 4 channels but lists 3",
    ),
    "channel count too low": (
        lines_replaced(9, "\t\tCHANNELS 2 Zrotation Xrotation Yrotation"),
        9,
        "CHANNELS declares 2 channels but lists more",
    ),
    "no channel count": (
        lines_replaced(9, "\t\tCHANNELS three Zrotation Xrotation Yrotation"),
        9,
        "CHANNELS needs a count, found 'three'",
    ),
    "a position twice": (
        lines_replaced(5, "\tCHANNELS 6 Xposition Xposition Zposition Zrotation Xrotation Yrotation"),
        5,
        "a position channel is listed twice",
    ),
    "missing brace": (lines_replaced(14), 14, "joint 'Hips' (line 2) is not closed before MOTION; a '}' is missing"),
    "missing brace at the end": (
        "\n".join(TINY_BVH.split("\n")[:13]) + "\n",
        13,
        "joint 'Chest' (line 6) is not closed at end of file; a '}' is missing",
    ),
    "extra brace": (lines_replaced(14, "\t}", "\t}"), 16, "expected 'ROOT', found '}' (one '}' too many above?)"),
    "ROOT inside a joint": (
        lines_replaced(6, "\tROOT Chest"),
        6,
        "ROOT inside joint 'Hips': a '}' is missing before it",
    ),
    "unexpected keyword": (lines_replaced(6, "\tJOINTS Chest"), 6, "unexpected 'JOINTS' in joint 'Hips'"),
    "End without Site": (lines_replaced(10, "\t\tEnd Sight"), 10, "expected 'End Site', found 'End Sight'"),
    "no ROOT": ("HIERARCHY\nMOTION\nFrames: 1\nFrame Time: 0.1\n0\n", 1, "no ROOT joint after HIERARCHY"),
    "no joint name": (lines_replaced(2, "ROOT"), 2, "joint without a name"),
    "Frames: 0": (lines_replaced(17, "Frames: 0").split("0 90 0")[0], 17, "'Frames: 0': the file has no motion"),
    "no frame rows": ("\n".join(TINY_BVH.split("\n")[:18]) + "\n", 17, "'Frames: 3' but no frame rows follow"),
    "bad Frames": (lines_replaced(17, "Frames: many"), 17, "'Frames:' needs a whole number, found 'many'"),
    "negative Frames": (lines_replaced(17, "Frames: -3"), 17, "'Frames:' needs a whole number, found '-3'"),
    "bad offset": (lines_replaced(8, "\t\tOFFSET 0 ten 0"), 8, "OFFSET needs three numbers, found 'ten'"),
    "infinite offset": (lines_replaced(8, "\t\tOFFSET 0 inf 0"), 8, "OFFSET values must be finite"),
    "huge offset": (lines_replaced(8, "\t\tOFFSET 0 2e9 0"), 8, "OFFSET values must be at most 1e+09 in magnitude"),
    "zero frame time": (
        lines_replaced(18, "Frame Time: 0"),
        18,
        "'Frame Time:' needs a positive number of seconds, found '0'",
    ),
    "slow frame time": (
        lines_replaced(18, "Frame Time: 11"),
        18,
        "'Frame Time: 11' is out of bounds: it must be 1e-06 to 10 seconds (0.1 to 1,000,000 frames per second)",
    ),
    "fast frame time": (
        lines_replaced(18, "Frame Time: 1e-7"),
        18,
        "'Frame Time: 1e-7' is out of bounds: it must be 1e-06 to 10 seconds (0.1 to 1,000,000 frames per second)",
    ),
    "not BVH": ("hello world\n", 1, "expected 'HIERARCHY' at the start of a BVH file, found 'hello'"),
    "empty": ("", 1, "empty file; a BVH file starts with HIERARCHY"),
}


@pytest.mark.parametrize("name", MALFORMED)
def test_malformed_input_names_file_and_line(name, tmp_path):
    """Each failure is one line, ``path:line: what is wrong``, the whole of it as written here."""
    text, line, problem = MALFORMED[name]
    path = tmp_path / "bad.bvh"
    path.write_bytes(text.encode())
    with pytest.raises(BvhSyntaxError) as caught:
        read_bvh(path)
    assert str(caught.value) == f"{path}:{line}: {problem}"
    assert caught.value.exit_code == 65


@pytest.mark.parametrize("chunk", [40, 1 << 20])
def test_rows_read_in_chunks_of_any_size_are_the_same_numbers_and_lines(chunk, monkeypatch):
    """The MOTION block is parsed in chunks of whole lines: tiny chunks (one or two rows each) give the same values,
    and a bad number in a later chunk is named at its own line."""
    monkeypatch.setattr(bvh_parse, "_CHUNK_BYTES", chunk)
    rows = [" ".join(str(k * 10 + c) for c in range(9)) for k in range(50)]
    text = TINY_BVH.split("MOTION")[0] + "MOTION\nFrames: 50\nFrame Time: 0.1\n" + "\n".join(rows) + "\n"
    motion = parse_bvh(text)
    np.testing.assert_array_equal(motion.channel_values, np.arange(50)[:, None] * 10 + np.arange(9))
    broken = text.replace("\n" + rows[37] + "\n", "\n" + rows[37].replace("372", "3x2") + "\n")
    with pytest.raises(BvhSyntaxError, match=r"^x:56: '3x2' is not a number$"):
        parse_bvh(broken, source="x")
    short = text.replace("\n" + rows[44] + "\n", "\n" + rows[44].rsplit(" ", 1)[0] + "\n")
    with pytest.raises(BvhSyntaxError, match=r"^x:63: frame row has 8 values, expected 9"):
        parse_bvh(short, source="x")


def test_line_endings_byte_order_marks_and_latin_1_names():
    """CR-only (classic Mac OS), CRLF and a UTF-8 byte order mark read as the plain file; a Latin-1 name is read
    as Latin-1; a wrong Frames: count warns (BvhWarning) when no warning list is given."""
    plain = parse_bvh(TINY_BVH)
    for variant in (TINY_BVH.replace("\n", "\r"), TINY_BVH.replace("\n", "\r\n"), "\ufeff" + TINY_BVH):
        again = parse_bvh(variant)
        assert again.skeleton.joint_names == ("Hips", "Chest") and same_bits(again.channel_values, plain.channel_values)
    latin = parse_bvh(TINY_BVH.replace("Chest", "Br\xfcst").encode("latin-1"))
    assert latin.skeleton.joint_names == ("Hips", "Br\xfcst")
    with pytest.warns(BvhWarning, match=r"^x:17: 'Frames: 5' but 3 frame rows follow; read 3 frames$"):
        parse_bvh(TINY_BVH.replace("Frames: 3", "Frames: 5"), source="x")
    assert parse_bvh(TINY_BVH.replace("Frames: 3", "Frames: 5"), warnings=[]).frame_count == 3


def test_binary_garbage_is_refused_without_hanging(tmp_path):
    path = tmp_path / "garbage.bvh"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    with pytest.raises(BvhSyntaxError, match="binary data"):
        read_bvh(path)
    path.write_bytes(bytes(range(128, 256)) * 10)
    with pytest.raises(BvhSyntaxError, match="expected 'HIERARCHY'"):
        read_bvh(path)


def test_missing_file_is_input_not_found(tmp_path):
    with pytest.raises(InputNotFoundError) as caught:
        read_bvh(tmp_path / "nope.bvh")
    assert caught.value.exit_code == 66


def test_failed_write_leaves_existing_file_untouched(tmp_path):
    target = tmp_path / "keep.bvh"
    target.write_text("precious")
    with pytest.raises(OutputError):
        write_bvh(parse_bvh(TINY_BVH), tmp_path / "missing-folder" / "x.bvh")
    assert target.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.bvh"]


def test_values_with_17_significant_digits_are_read_exactly():
    """Every number is the double nearest its decimal text (Python's own float(), correctly rounded, is the
    reference): 19 digits, the smallest normal and subnormal magnitudes, the largest double below the 1e9 bound,
    and in the OFFSET and the Frame Time too. The largest finite double is read exactly and refused as out of
    bounds, its value named in full."""
    row = [
        "0.1234567890123456789",
        "1e-300",
        "-2.2250738585072014e-308",
        "5e-324",
        "999999999.99999988",
        "-123456.78901234567",
        "0.30000000000000004",
        "1e9",
        "-0",
    ]
    text = (
        "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0.1234567890123456789 1e-300 -999999999.99999988\n"
        "\tCHANNELS 9 Xposition Yposition Zposition Zrotation Xrotation Yrotation Xrotation Yrotation Zrotation\n"
        "\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.0083333333333333332\n"
        + " ".join(row)
        + "\n"
        + " ".join(reversed(row))
        + "\n"
    )
    motion = parse_bvh(text)
    expected = np.array([[float(v) for v in row], [float(v) for v in reversed(row)]])
    assert same_bits(motion.channel_values, expected)
    assert same_bits(motion.skeleton.offsets[0], np.array([0.1234567890123456789, 1e-300, -999999999.99999988]))
    assert motion.frame_time == float("0.0083333333333333332") and motion.frame_time != 0.0083333
    assert expected[0, 4] != 1e9 and expected[0, 1] != 0.0  # the test's own values are what they claim
    huge = text.replace("999999999.99999988 -123456", "1.7976931348623157e308 -123456", 1)
    with pytest.raises(BvhSyntaxError, match=r"value 1\.7976931348623157e\+308 in channel 5 of frame 0 is beyond"):
        parse_bvh(huge)
    assert format_bvh(motion).count("0.12345678901234568") == 3  # written back as the shortest exact decimals
