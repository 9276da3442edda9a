"""Known answers of the BVH parser: tiny hand-written files, the exact values read from them, and the whole
one-line message (``path:line: problem``) of each kind of input it refuses, at the line counted by hand here."""

import numpy as np
import pytest

from mocapshape.errors import BvhSyntaxError
from mocapshape.io import bvh_parse
from mocapshape.io.bvh_parse import parse_bvh
from mocapshape.model.skeleton import EndSite

# Line 1 HIERARCHY, 2 ROOT A, 3 {, 4 OFFSET, 5 CHANNELS (2), 6-9 End Site, 10 }; MOTION is line 11.
HEAD = (
    "HIERARCHY\nROOT A\n{\n\tOFFSET 0 0 0\n\tCHANNELS 2 Xposition Zrotation\n"
    "\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n"
)
OPEN = "HIERARCHY\nROOT A\n{\n"  # lines 1-3: a root opened, nothing in it yet
ONE_ROOT = OPEN + "\tOFFSET 0 0 0\n}\n"  # lines 1-5: a root without channels
# Lines 1-9: one channel; the first frame row is line 10.
ONE_CHANNEL = OPEN + "\tOFFSET 0 0 0\n\tCHANNELS 1 Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n"
LONG = "q" * 45  # a token longer than the 40 characters a message quotes
CUT = "'" + "q" * 40 + "'"
ALL_CHANNELS = "Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation"
BOUNDS = "it must be 1e-06 to 10 seconds (0.1 to 1,000,000 frames per second)"


def motion_text(rows: str, frames: int = 2) -> str:
    """HEAD's skeleton (2 channels) with MOTION on line 11, Frames on 12, Frame Time on 13, rows from line 14."""
    return HEAD + f"MOTION\nFrames: {frames}\nFrame Time: 0.5\n" + rows


def problem(text: str, **options) -> str:
    """The message parse_bvh refuses ``text`` with, read as the file ``t.bvh``."""
    with pytest.raises(BvhSyntaxError) as caught:
        parse_bvh(text, source="t.bvh", **options)
    return str(caught.value)


CUT_SHORT = {  # a hierarchy that ends where a token is due: text, line, problem
    "no hierarchy before MOTION": (
        "MOTION\nFrames: 1\nFrame Time: 0.5\n",
        1,
        "expected HIERARCHY, found nothing before MOTION",
    ),
    "OFFSET cut short before MOTION": (
        OPEN + "\tOFFSET 0 0\nMOTION\n",
        4,
        "expected an OFFSET value, found nothing before MOTION",
    ),
    "OFFSET cut short at the end of the file": (
        OPEN + "\tOFFSET 0 0\n",
        4,
        "expected an OFFSET value, found nothing at end of file",
    ),
    "no OFFSET": (OPEN + "MOTION\n", 3, "expected 'OFFSET', found nothing before MOTION"),
    "no channel count": (
        OPEN + "\tOFFSET 0 0 0\n\tCHANNELS\nMOTION\n",
        5,
        "expected a channel count, found nothing before MOTION",
    ),
    "End without Site": (OPEN + "\tOFFSET 0 0 0\n\tEnd\nMOTION\n", 5, "expected 'Site', found nothing before MOTION"),
    "End Site without its brace": (
        OPEN + "\tOFFSET 0 0 0\n\tEnd Site\nMOTION\n",
        5,
        "expected '{', found nothing before MOTION",
    ),
}


@pytest.mark.parametrize("name", CUT_SHORT)
def test_a_hierarchy_cut_short_says_what_was_due_and_where(name):
    """Running out of tokens names the token that was due, 'before MOTION' or 'at end of file', at the last line."""
    text, line, expected = CUT_SHORT[name]
    assert problem(text) == f"t.bvh:{line}: {expected}"


OWN_LINE = {  # a wrong token followed by more on a later line: text, the wrong token's line, problem
    "not HIERARCHY": ("hello\nworld\n", 1, "expected 'HIERARCHY' at the start of a BVH file, found 'hello'"),
    "a word between roots": (
        ONE_ROOT + "Extra\nROOT B\n{\n\tOFFSET 0 0 0\n}\nMOTION\n",
        6,
        "expected 'ROOT', found 'Extra'",
    ),
    "a wrong brace": ("HIERARCHY\nROOT A\n(\n\tOFFSET 0 0 0\n}\n", 3, "expected '{', found '('"),
    "a misspelled OFFSET": (OPEN + "\tOFSET\n\t0 0 0\n", 4, "expected 'OFFSET', found 'OFSET'"),
    "a word in an OFFSET": (OPEN + "\tOFFSET 0 0 x\n\tCHANNELS 0\n", 4, "OFFSET needs three numbers, found 'x'"),
    "a word for a channel count": (
        OPEN + "\tOFFSET 0 0 0\n\tCHANNELS six\n}\n",
        5,
        "CHANNELS needs a count, found 'six'",
    ),
    "ROOT inside a joint": (
        OPEN + "\tOFFSET 0 0 0\n\tROOT\n\tB\n",
        5,
        "ROOT inside joint 'A': a '}' is missing before it",
    ),
    "a stray word in a joint": (OPEN + "\tOFFSET 0 0 0\n\tJOINTS\n\tB\n", 5, "unexpected 'JOINTS' in joint 'A'"),
    "a joint name used twice": (
        OPEN + "\tOFFSET 0 0 0\n\tJOINT A\n\t{\n",
        5,
        "joint name 'A' is used twice (lines 2 and 5); joints are matched, mapped and written by name, so each must "
        "be unique: rename one",
    ),
}


@pytest.mark.parametrize("name", OWN_LINE)
def test_a_wrong_token_is_named_at_its_own_line(name):
    """The message names the line of the wrong token, not that of the token after it (here on the next line)."""
    text, line, expected = OWN_LINE[name]
    assert problem(text) == f"t.bvh:{line}: {expected}"


QUOTED_40 = {  # a token of 45 characters where another is due: text, line, problem quoting its first 40
    "for HIERARCHY": (LONG + "\n", 1, f"expected 'HIERARCHY' at the start of a BVH file, found {CUT}"),
    "for ROOT": (ONE_ROOT + LONG + "\n", 6, f"expected 'ROOT', found {CUT}"),
    "in an OFFSET": (OPEN + f"\tOFFSET 0 0 {LONG}\n", 4, f"OFFSET needs three numbers, found {CUT}"),
    "for a channel count": (OPEN + f"\tOFFSET 0 0 0\n\tCHANNELS {LONG}\n", 5, f"CHANNELS needs a count, found {CUT}"),
    "for a channel name": (
        OPEN + f"\tOFFSET 0 0 0\n\tCHANNELS 1 {LONG}\n",
        5,
        f"unknown channel {CUT}; expected one of {ALL_CHANNELS}",
    ),
    "after End": (OPEN + f"\tOFFSET 0 0 0\n\tEnd {LONG}\n", 5, f"expected 'End Site', found 'End {'q' * 40}'"),
    "in a joint": (OPEN + f"\tOFFSET 0 0 0\n\t{LONG}\n", 5, f"unexpected {CUT} in joint 'A'"),
    "for Frames": (HEAD + f"MOTION\nFrames: {LONG}\n", 12, f"'Frames:' needs a whole number, found {CUT}"),
    "for Frame Time": (
        HEAD + f"MOTION\nFrames: 1\nFrame Time: {LONG}\n",
        13,
        f"'Frame Time:' needs a positive number of seconds, found {CUT}",
    ),
    "for a tiny Frame Time": (
        HEAD + "MOTION\nFrames: 1\nFrame Time: 0." + "0" * 45 + "1\n",
        13,
        f"'Frame Time: 0.{'0' * 38}' is out of bounds: {BOUNDS}",
    ),
    "in a frame row": (motion_text(f"1 {LONG}\n", frames=1), 14, f"{CUT} is not a number"),
}


@pytest.mark.parametrize("name", QUOTED_40)
def test_a_long_token_is_quoted_by_its_first_40_characters(name):
    """A message quotes at most 40 characters of the token it names, so that it stays one short line."""
    text, line, expected = QUOTED_40[name]
    assert problem(text) == f"t.bvh:{line}: {expected}"


CHANNEL_ERRORS = {  # all on line 5, the CHANNELS line
    "an unknown channel": ("CHANNELS 2 Xrotation X", f"unknown channel 'X'; expected one of {ALL_CHANNELS}"),
    "a JOINT where a channel is due": (
        "CHANNELS 3 Xrotation JOINT B",
        f"unknown channel 'JOINT'; expected one of {ALL_CHANNELS} (CHANNELS declares 3 but lists 1)",
    ),
    "an End where a channel is due": (
        "CHANNELS 2 Zrotation end Site",
        f"unknown channel 'end'; expected one of {ALL_CHANNELS} (CHANNELS declares 2 but lists 1)",
    ),
    "a brace where a channel is due": (
        "CHANNELS 2 Zrotation }",
        f"unknown channel '}}'; expected one of {ALL_CHANNELS} (CHANNELS declares 2 but lists 1)",
    ),
}


@pytest.mark.parametrize("name", CHANNEL_ERRORS)
def test_a_bad_channel_name_is_named_and_a_keyword_in_its_place_hints_at_the_count(name):
    """A keyword or brace read as a channel name means the count is too high: the message says so; a plain
    unknown name does not get that hint."""
    channels, expected = CHANNEL_ERRORS[name]
    assert problem(OPEN + f"\tOFFSET 0 0 0\n\t{channels}\n") == f"t.bvh:5: {expected}"


def test_channel_names_may_continue_on_the_next_lines_in_any_case():
    """The names of a CHANNELS count may run on over the next lines; any case reads as the canonical spelling."""
    text = OPEN + "\tOFFSET 0 0 0\n\tCHANNELS 3\n\t\txrotation YROTATION\n\t\tZrotation\n}\n"
    motion = parse_bvh(text + "MOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3\n")
    assert motion.skeleton.channels == (("Xrotation", "Yrotation", "Zrotation"),)
    np.testing.assert_array_equal(motion.channel_values, [[1, 2, 3]])


def test_a_hierarchy_on_one_line_with_braces_against_the_words_is_read():
    """Braces need no spaces around them, a name's words are joined by one space, and after its CHANNELS a
    joint's next keyword may follow on the same line."""
    text = (
        "HIERARCHY\nROOT \tLeft  Hip{OFFSET 1 2 3 CHANNELS 2 Xposition Zrotation JOINT B{OFFSET 0 1 0 "
        "End Site{OFFSET 0 0 5}}}\nMOTION\nFrames: 1\nFrame Time: 0.5\n7 8\n"
    )
    motion = parse_bvh(text)
    skeleton = motion.skeleton
    assert skeleton.joint_names == ("Left Hip", "B")
    assert list(skeleton.parents) == [-1, 0]
    np.testing.assert_array_equal(skeleton.offsets, [[1, 2, 3], [0, 1, 0]])
    assert skeleton.channels == (("Xposition", "Zrotation"), ())
    assert skeleton.end_sites == (EndSite(1, (0.0, 0.0, 5.0)),)
    np.testing.assert_array_equal(motion.channel_values, [[7, 8]])
    assert motion.frame_time == 0.5


def test_an_offset_at_the_bound_is_read():
    """An OFFSET of exactly 1e9 in magnitude is within the bound."""
    motion = parse_bvh(OPEN + "\tOFFSET -1e9 0 1e9\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n")
    np.testing.assert_array_equal(motion.skeleton.offsets, [[-1e9, 0, 1e9]])


def test_a_skeleton_without_channels_has_the_declared_number_of_empty_frames():
    """With no channels there are no rows to count: 'Frames: 2' makes two frames of no values."""
    motion = parse_bvh(ONE_ROOT + "MOTION\nFrames: 2\nFrame Time: 0.5\n")
    assert motion.channel_values.shape == (2, 0)
    assert motion.frame_count == 2 and motion.frame_time == 0.5


def test_a_one_channel_file_reads_its_column_and_refuses_a_lone_bad_value():
    """One channel: each row is one number; a row that is one word is not a number (named at its line, 10)."""
    motion = parse_bvh(ONE_CHANNEL.replace("Frames: 1", "Frames: 2") + "5\n-6.5\n")
    np.testing.assert_array_equal(motion.channel_values, [[5], [-6.5]])
    assert problem(ONE_CHANNEL + "x\n") == "t.bvh:10: 'x' is not a number"


MOTION_HEADER = {  # text, line, problem
    "MOTION at the very end": (HEAD + "MOTION", 11, "expected 'Frames: N' after MOTION"),
    "only blank lines after MOTION": (HEAD + "MOTION\n\n\n", 11, "expected 'Frames: N' after MOTION"),
    "nothing after Frames": (HEAD + "MOTION\nFrames: 1\n", 12, "expected 'Frame Time: seconds' after the Frames line"),
    "Frames at the very end": (HEAD + "MOTION\nFrames: 1", 12, "expected 'Frame Time: seconds' after the Frames line"),
    "blank lines before a bad Frames": (
        HEAD + "MOTION\n\n \t\nFrames: x\n",
        14,
        "'Frames:' needs a whole number, found 'x'",
    ),
}


@pytest.mark.parametrize("name", MOTION_HEADER)
def test_a_missing_motion_header_line_is_named_after_the_line_before_it(name):
    """A missing Frames or Frame Time line is reported at the line it should follow; blank lines are counted."""
    text, line, expected = MOTION_HEADER[name]
    assert problem(text) == f"t.bvh:{line}: {expected}"


def test_strict_mode_refuses_a_wrong_frame_count_with_the_whole_message():
    """Strict mode turns the 'Frames:' repair into an error at the Frames line, marked as strict."""
    text = motion_text("1 2\n3 4\n", frames=3)
    assert problem(text, strict=True) == "t.bvh:12: 'Frames: 3' but 2 frame rows follow (strict mode)"


def test_a_value_beyond_the_bound_is_named_by_its_channel_and_one_at_the_bound_is_read():
    """1e9 is within the bound and -2e9 beyond it: the message names the channel of -2e9, not that of 1e9."""
    np.testing.assert_array_equal(parse_bvh(motion_text("1e9 -1e9\n", frames=1)).channel_values, [[1e9, -1e9]])
    assert problem(motion_text("1e9 -2e9\n", frames=1)) == (
        "t.bvh:14: value -2000000000.0 in channel 2 of frame 0 is beyond the bound of 1e+09 in magnitude"
    )


ROW_ERRORS = {  # rows from line 14: text, line, problem
    "a short last row": (motion_text("1 2\n3\n"), 15, "frame row has 1 values, expected 2 (one per declared channel)"),
    "a frame wrapped over the last two lines": (
        motion_text("1 2\n3\n4\n"),
        15,
        "frame row has 1 values, expected 2 (one per declared channel); it looks like one frame wrapped over two lines",
    ),
    "a lone punctuation mark": (motion_text("1 2\n3 !\n"), 15, "'!' is not a number"),
    "a bad number after a blank line": (motion_text("\n1 2\n3 x\n"), 16, "'x' is not a number"),
    "a control character after a blank line": (
        motion_text("\n1 2\n3 \x07 4\n"),
        16,
        "control character b'\\x07' in the MOTION block",
    ),
    "CRLF line endings": (motion_text("1 2\n3 x\n").replace("\n", "\r\n"), 15, "'x' is not a number"),
    "blank lines but no rows": (motion_text("\n \n"), 12, "'Frames: 2' but no frame rows follow"),
}


@pytest.mark.parametrize("name", ROW_ERRORS)
def test_a_bad_frame_row_is_named_at_its_line(name):
    """Each refused row is named at its own line, counting blank lines and CRLF line ends as one line each."""
    text, line, expected = ROW_ERRORS[name]
    assert problem(text) == f"t.bvh:{line}: {expected}"


def test_a_last_chunk_of_blank_lines_adds_no_frames(monkeypatch):
    """Blank lines after the last row are no frames, also when they fall in a chunk of their own."""
    monkeypatch.setattr(bvh_parse, "_CHUNK_BYTES", 4)
    motion = parse_bvh(motion_text("1 2\n3 4\n\n \n"))
    np.testing.assert_array_equal(motion.channel_values, [[1, 2], [3, 4]])


def test_the_fallback_for_an_unexplained_misread_names_the_first_line_of_its_chunk():
    """If numpy misread a chunk whose every token is a number, the message still names the file and a line."""
    with pytest.raises(BvhSyntaxError) as caught:
        bvh_parse._raise_bad_token(b"1 2\n3 4\n", "t.bvh", 7)
    assert str(caught.value) == "t.bvh:7: unreadable number in the MOTION block"


def test_text_without_a_source_is_named_bvh_in_angle_brackets():
    """parse_bvh without a source names its text '<bvh>' in messages."""
    with pytest.raises(BvhSyntaxError) as caught:
        parse_bvh("")
    assert str(caught.value) == "<bvh>:1: empty file; a BVH file starts with HIERARCHY"


@pytest.mark.parametrize(("text", "line"), [("\nHIERARCHY\n\x00x\n\x00\n", 3), ("\x00HIERARCHY\n", 1)])
def test_the_first_nul_byte_is_named_at_its_line(text, line):
    """A NUL byte, also the very first byte, refuses the file at the line of the first NUL."""
    assert problem(text) == f"t.bvh:{line}: binary data (NUL byte) in what should be a BVH text file"


def test_a_frame_count_warning_is_attributed_to_the_caller_of_parse_bvh():
    """Without a warning list the repair warns as BvhWarning, attributed to parse_bvh's caller, not to the parser
    (its caller is this file, or mutmut's trampoline when mutation testing)."""
    with pytest.warns(bvh_parse.BvhWarning) as caught:
        parse_bvh(motion_text("1 2\n", frames=3), source="t.bvh")
    assert [str(w.message) for w in caught] == ["t.bvh:12: 'Frames: 3' but 1 frame rows follow; read 1 frames"]
    assert caught[0].filename != bvh_parse.__file__
