"""BVH text parsing: ``parse_bvh(data) -> Motion``, the grammar and policies of :mod:`mocapshape.io.bvh`.

The HIERARCHY section is decoded as text and read token by token (iteratively: no recursion limit on deep files);
the MOTION block is parsed from the bytes with numpy, in chunks of about 1 MB of whole lines. Values are kept as read
(file units, degrees for angles); problems raise :class:`BvhSyntaxError` as ``path:line: problem``.

Public names: parse_bvh, BvhWarning.
"""

import re
import warnings as _warnings
from typing import NoReturn

import numpy as np

from ..errors import BvhSyntaxError
from ..limits import MAX_FRAME_TIME, MAX_VALUE, MIN_FRAME_TIME
from ..model.motion import Motion
from ..model.skeleton import POSITION_CHANNELS, ROTATION_CHANNELS, EndSite, Skeleton

_CHANNEL_NAMES = {name.lower(): name for name in POSITION_CHANNELS + ROTATION_CHANNELS}
_FRAMES = re.compile(r"^\s*frames\s*:\s*(\S*)\s*$", re.IGNORECASE)
_FRAME_TIME = re.compile(r"^\s*frame\s*time\s*:\s*(\S*)\s*$", re.IGNORECASE)
_MOTION_LINE = re.compile(rb"^[ \t]*MOTION[ \t]*\r?$", re.IGNORECASE | re.MULTILINE)


class BvhWarning(UserWarning):
    """A file that was read, but with a documented repair (e.g. a wrong ``Frames:`` count)."""


def parse_bvh(
    data: bytes | str, *, source: str = "<bvh>", strict: bool = False, warnings: list[str] | None = None
) -> Motion:
    """Parse BVH text (bytes or str) into a :class:`Motion`; see :func:`~mocapshape.io.bvh.read_bvh`.

    Only the hierarchy is decoded as text; the MOTION block is parsed from the bytes in chunks of about 1 MB, so the
    peak memory stays near twice the file size.
    """
    if isinstance(data, str):
        data = data.encode("utf-8")
    if b"\r" in data and b"\n" not in data:
        data = data.replace(b"\r", b"\n")  # CR-only line endings (classic Mac OS)
    if not data.strip():
        raise BvhSyntaxError("empty file; a BVH file starts with HIERARCHY", source, 1)
    nul = data.find(b"\x00")
    if nul >= 0:
        raise BvhSyntaxError(
            "binary data (NUL byte) in what should be a BVH text file", source, data.count(b"\n", 0, nul) + 1
        )
    motion = _MOTION_LINE.search(data)
    lines = _decode(data[: motion.start()] if motion else data).split("\n")
    motion_line = len(lines) - 1 if motion else None  # 0-based index of the MOTION line
    skeleton = _HierarchyParser(lines, motion_line, source).parse()  # raises when there is no MOTION line
    assert motion is not None and motion_line is not None
    values, frame_time, notes = _parse_motion(
        data, motion.end(), motion_line + 1, skeleton.channel_count, source, strict
    )
    for note in notes:
        if warnings is not None:
            warnings.append(note)
        else:
            _warnings.warn(note, BvhWarning, stacklevel=2)
    return Motion(skeleton, values, frame_time, source)


def _decode(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


class _HierarchyParser:
    """Token-by-token reader of the HIERARCHY section (lines before MOTION)."""

    def __init__(self, lines: list[str], motion_line: int | None, source: str):
        self.source = source
        end = len(lines) if motion_line is None else motion_line
        self.tokens = [
            (token, number + 1)
            for number, line in enumerate(lines[:end])
            for token in line.replace("{", " { ").replace("}", " } ").split()
        ]
        self.position = 0
        self.motion_line = motion_line
        self.last_line = max((n + 1 for n, line in enumerate(lines[:end]) if line.strip()), default=1)
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[tuple[float, float, float]] = []
        self.channels: list[tuple[str, ...]] = []
        self.end_sites: list[EndSite] = []
        self.joint_lines: list[int] = []
        self.seen: dict[str, int] = {}  # joint name -> its line

    def error(self, problem: str, line: int | None = None) -> NoReturn:
        raise BvhSyntaxError(problem, self.source, line if line is not None else self.line())

    def line(self) -> int:
        if self.position < len(self.tokens):
            return self.tokens[self.position][1]
        return self.last_line

    def peek(self) -> str | None:
        return self.tokens[self.position][0] if self.position < len(self.tokens) else None

    def take(self, what: str) -> tuple[str, int]:
        if self.position >= len(self.tokens):
            where = "before MOTION" if self.motion_line is not None else "at end of file"
            self.error(f"expected {what}, found nothing {where}")
        token = self.tokens[self.position]
        self.position += 1
        return token

    def expect(self, keyword: str) -> int:
        token, line = self.take(repr(keyword))
        if token.upper() != keyword.upper():
            self.error(f"expected {keyword!r}, found {token!r}", line)
        return line

    def parse(self) -> Skeleton:
        token, line = self.take("HIERARCHY")
        if token.upper() != "HIERARCHY":
            self.error(f"expected 'HIERARCHY' at the start of a BVH file, found {token[:40]!r}", line)
        if self.peek() is None:
            self.error("no ROOT joint after HIERARCHY")
        while self.peek() is not None:
            token, line = self.take("ROOT")
            if token.upper() != "ROOT":
                extra = " (one '}' too many above?)" if token == "}" else ""
                self.error(f"expected 'ROOT', found {token[:40]!r}{extra}", line)
            self.joint(parent=-1, line=line)
        if self.motion_line is None:
            self.error("no MOTION section after the hierarchy", self.last_line)
        return Skeleton(
            tuple(self.names),
            np.array(self.parents, int),
            np.array(self.offsets).reshape(-1, 3),
            tuple(self.channels),
            tuple(self.end_sites),
        )

    def name(self, keyword_line: int) -> str:
        parts = []
        while self.peek() not in (None, "{") and self.tokens[self.position][1] == keyword_line:
            parts.append(self.take("name")[0])
        if not parts:
            self.error("joint without a name", keyword_line)
        return " ".join(parts)

    def offset(self) -> tuple[float, float, float]:
        line = self.expect("OFFSET")
        numbers = []
        for _ in range(3):
            token, token_line = self.take("an OFFSET value")
            try:
                numbers.append(float(token))
            except ValueError:
                self.error(f"OFFSET needs three numbers, found {token[:40]!r}", token_line)
        if not all(np.isfinite(numbers)):
            self.error("OFFSET values must be finite", line)
        if not all(abs(v) <= MAX_VALUE for v in numbers):
            self.error(f"OFFSET values must be at most {MAX_VALUE:g} in magnitude", line)
        return numbers[0], numbers[1], numbers[2]

    def channel_list(self) -> tuple[str, ...]:
        line = self.expect("CHANNELS")
        token, _ = self.take("a channel count")
        if not token.isdigit():
            self.error(f"CHANNELS needs a count, found {token[:40]!r}", line)
        names: list[str] = []
        for _ in range(int(token)):
            upcoming = self.peek()
            if upcoming is None or (self.tokens[self.position][1] != line and upcoming.lower() not in _CHANNEL_NAMES):
                self.error(f"CHANNELS declares {token} channels but lists {len(names)}", line)
            name, name_line = self.take("a channel name")
            if name.lower() not in _CHANNEL_NAMES:
                self.error(
                    f"unknown channel {name[:40]!r}; expected one of {', '.join(POSITION_CHANNELS + ROTATION_CHANNELS)}"
                    + (
                        f" (CHANNELS declares {token} but lists {len(names)})"
                        if name in "{}" or name.upper() in ("JOINT", "END", "OFFSET")
                        else ""
                    ),
                    name_line,
                )
            names.append(_CHANNEL_NAMES[name.lower()])
        if any(names.count(n) > 1 for n in POSITION_CHANNELS if n in names):
            self.error("a position channel is listed twice", line)
        upcoming = self.peek()
        if upcoming is not None and self.tokens[self.position][1] == line and upcoming.lower() in _CHANNEL_NAMES:
            self.error(f"CHANNELS declares {token} channels but lists more", line)
        return tuple(names)

    def joint(self, parent: int, line: int) -> None:
        """Read one ROOT/JOINT block, with its children, iteratively (no recursion limit on deep files)."""
        stack = [self.open_joint(parent, line)]
        while stack:
            current = stack[-1]
            if self.peek() is None:
                where = "before MOTION" if self.motion_line is not None else "at end of file"
                self.error(
                    f"joint {self.names[current]!r} (line {self.joint_lines[current]}) is not closed {where}; "
                    "a '}' is missing"
                )
            token, line = self.take("'}'")
            keyword = token.upper()
            if keyword == "}":
                stack.pop()
            elif keyword == "JOINT":
                stack.append(self.open_joint(current, line))
            elif keyword == "END":
                site, site_line = self.take("'Site'")
                if site.upper() != "SITE":
                    self.error(f"expected 'End Site', found 'End {site[:40]}'", site_line)
                self.expect("{")
                self.end_sites.append(EndSite(current, self.offset()))
                self.expect("}")
            elif keyword == "ROOT":
                self.error(f"ROOT inside joint {self.names[current]!r}: a '}}' is missing before it", line)
            else:
                self.error(f"unexpected {token[:40]!r} in joint {self.names[current]!r}", line)

    def open_joint(self, parent: int, line: int) -> int:
        name = self.name(line)
        if name in self.seen:
            self.error(
                f"joint name {name!r} is used twice (lines {self.seen[name]} and {line}); joints are matched, mapped "
                "and written by name, so each must be unique: rename one",
                line,
            )
        self.seen[name] = line
        self.expect("{")
        index = len(self.names)
        self.names.append(name)
        self.joint_lines.append(line)
        self.parents.append(parent)
        self.offsets.append(self.offset())
        self.channels.append(self.channel_list() if (self.peek() or "").upper() == "CHANNELS" else ())
        return index


def _next_line(data: bytes, position: int, number: int):
    """The next non-blank line at or after ``position``: (text, its 1-based number, position after it)."""
    while position < len(data):
        end = data.find(b"\n", position)
        end = len(data) if end < 0 else end + 1
        text = _text(data[position:end]).strip()
        if text:
            return text, number, end
        position, number = end, number + 1
    return None, number, position


def _parse_motion(data, position, motion_line, channel_count, source, strict):
    """Parse what follows the MOTION line: returns (values (frames, channels), frame_time, warnings)."""
    position = data.find(b"\n", position)
    position = len(data) if position < 0 else position + 1
    text, frames_line, position = _next_line(data, position, motion_line + 1)
    frames_match = _FRAMES.match(text or "")
    if frames_match is None:
        raise BvhSyntaxError("expected 'Frames: N' after MOTION", source, frames_line if text else motion_line)
    try:
        declared = int(frames_match.group(1))
        if declared < 0:
            raise ValueError
    except ValueError:
        raise BvhSyntaxError(
            f"'Frames:' needs a whole number, found {frames_match.group(1)[:40]!r}", source, frames_line
        ) from None
    text, time_line, position = _next_line(data, position, frames_line + 1)
    time_match = _FRAME_TIME.match(text or "")
    if time_match is None:
        raise BvhSyntaxError(
            "expected 'Frame Time: seconds' after the Frames line", source, time_line if text else frames_line
        )
    try:
        frame_time = float(time_match.group(1))
        if not (np.isfinite(frame_time) and frame_time > 0):
            raise ValueError
    except ValueError:
        raise BvhSyntaxError(
            f"'Frame Time:' needs a positive number of seconds, found {time_match.group(1)[:40]!r}", source, time_line
        ) from None
    if not MIN_FRAME_TIME <= frame_time <= MAX_FRAME_TIME:
        raise BvhSyntaxError(
            f"'Frame Time: {time_match.group(1)[:40]}' is out of bounds: it must be {MIN_FRAME_TIME:g} to "
            f"{MAX_FRAME_TIME:g} seconds ({1 / MAX_FRAME_TIME:g} to {1 / MIN_FRAME_TIME:,.0f} frames per second)",
            source,
            time_line,
        )
    if channel_count == 0:
        values, row_lines = np.zeros((declared, 0)), np.zeros(declared, int)
    else:
        values, row_lines = _parse_rows(data, position, channel_count, source, time_line + 1)
    notes = []
    rows = len(values)
    if rows == 0:
        problem = (
            "'Frames: 0': the file has no motion" if declared == 0 else f"'Frames: {declared}' but no frame rows follow"
        )
        raise BvhSyntaxError(problem, source, frames_line)
    if rows != declared:
        message = f"'Frames: {declared}' but {rows} frame rows follow"
        if strict:
            raise BvhSyntaxError(message + " (strict mode)", source, frames_line)
        notes.append(f"{source}:{frames_line}: {message}; read {rows} frames")
    bad = np.flatnonzero(~np.all(np.isfinite(values), axis=1))
    if len(bad):
        column = int(np.flatnonzero(~np.isfinite(values[bad[0]]))[0])
        raise BvhSyntaxError(
            f"non-finite value {float(values[bad[0], column])!r} in channel {column + 1} of frame {bad[0]}",
            source,
            int(row_lines[bad[0]]),
        )
    huge = np.flatnonzero(np.any(np.abs(values) > MAX_VALUE, axis=1))
    if len(huge):
        column = int(np.flatnonzero(np.abs(values[huge[0]]) > MAX_VALUE)[0])
        raise BvhSyntaxError(
            f"value {float(values[huge[0], column])!r} in channel {column + 1} of frame {huge[0]} is beyond the "
            f"bound of {MAX_VALUE:g} in magnitude",
            source,
            int(row_lines[huge[0]]),
        )
    return values, frame_time, notes


_CHUNK_BYTES = 1 << 20


def _parse_rows(data: bytes, position: int, channel_count: int, source: str, first_line: int):
    """Frame rows from ``data[position:]``: values (rows, channels) and each row's 1-based line number.

    Vectorized per chunk of about 1 MB of whole lines: token starts from a whitespace mask, tokens per line by
    bincount, numbers by ``np.fromstring``; values go straight into one preallocated array.
    """
    values = np.empty((data.count(b"\n", position) + 1, channel_count))
    line_numbers = np.empty(len(values), dtype=np.int64)
    rows, line = 0, first_line
    while position < len(data):
        end = data.find(b"\n", position + _CHUNK_BYTES)
        end = len(data) if end < 0 else end + 1
        chunk = data[position:end]
        raw = np.frombuffer(chunk, dtype=np.uint8)
        space = raw <= 32
        starts = np.flatnonzero(space[:-1] & ~space[1:]) + 1
        if not space[0]:
            starts = np.concatenate(([0], starts))
        newlines = np.flatnonzero(raw == 10)
        counts = np.bincount(np.searchsorted(newlines, starts), minlength=len(newlines) + 1)
        row_lines = np.flatnonzero(counts)
        row_counts = counts[row_lines]
        wrong = np.flatnonzero(row_counts != channel_count)
        if len(wrong):
            k = wrong[0]
            problem = f"frame row has {row_counts[k]} values, expected {channel_count} (one per declared channel)"
            if k + 1 < len(row_counts) and row_counts[k] + row_counts[k + 1] == channel_count:
                problem += "; it looks like one frame wrapped over two lines"
            raise BvhSyntaxError(problem, source, int(row_lines[k]) + line)
        try:
            with _warnings.catch_warnings():
                _warnings.simplefilter("ignore")
                # a chunk of blank lines only has no numbers (np.fromstring would read a bogus -1.0 from it)
                numbers = np.fromstring(chunk, dtype=np.float64, sep=" ") if len(starts) else np.zeros(0)
        except ValueError:
            numbers = np.zeros(0)
        if numbers.size != len(starts):
            _raise_bad_token(chunk, source, line)
        values[rows : rows + len(row_lines)] = numbers.reshape(len(row_lines), channel_count)
        line_numbers[rows : rows + len(row_lines)] = row_lines + line
        rows += len(row_lines)
        line += len(newlines)
        position = end
    return values[:rows], line_numbers[:rows]


def _raise_bad_token(chunk: bytes, source, first_line):
    """Find the first token that is not a number (slow path, only on error); tokens split as the fast path does."""
    line, counted = first_line, 0
    for match in re.finditer(rb"[^\x00-\x20]+", chunk):
        token = match.group()
        try:
            if b"_" in token:  # float() takes 1_000, the fast path does not
                raise ValueError
            float(token)
        except ValueError:
            line += chunk.count(b"\n", counted, match.start())
            raise BvhSyntaxError(f"{_text(token)[:40]!r} is not a number", source, line) from None
    control = re.search(rb"[\x00-\x08\x0e-\x1f]", chunk)
    if control:
        line += chunk.count(b"\n", 0, control.start())
        raise BvhSyntaxError(f"control character {control.group()!r} in the MOTION block", source, line)
    raise BvhSyntaxError("unreadable number in the MOTION block", source, first_line)


def _text(data: bytes) -> str:
    """Bytes of a file as text for messages and keywords: UTF-8 where they are, else Latin-1."""
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")
