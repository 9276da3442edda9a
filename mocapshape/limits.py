"""The documented bounds of what mocapshape reads and makes (README "Bounds and limits").

- Frame time: ``MIN_FRAME_TIME <= frame time <= MAX_FRAME_TIME`` seconds (1 microsecond to 10 s, i.e. 0.1 to
  1,000,000 frames per second). Capture systems run from a few Hz to a few kHz, and keyframed or time-lapse files
  rarely go below 1 fps; outside this range a frame time is a typo or corruption (``1e308``, ``1e-320``), and inside
  it every rate, duration and frame count that the operations derive stays a finite float.
- Channel values and offsets: finite and at most ``MAX_VALUE`` (1e9) in magnitude. That is 10,000 km in
  centimetres, or 2.8 million turns in degrees; with the frame-time bound, speeds, their squares and their sums
  over any file stay far from overflow.
- Frames made by an operation (``blend --frame-count``, the frames a blend's timing or ``--analysis-rate`` asks for):
  at most ``MAX_FRAMES`` (100,000: about 14 minutes at 120 fps). A blend of 100,000 frames of a 31-joint
  skeleton takes about a minute and 2 GB; the bound keeps every request within that.
- Input size: a BVH file of at most ``MAX_FILE_BYTES`` (1 GiB; reading costs about twice the file size in
  memory). Devices (``/dev/zero``) are refused; pipes are read up to the same size.

What mocapshape writes obeys the same bounds (an operation whose result would not is refused), so every file it
writes, it reads back.

Public names: the constants above, FPS_RANGE, check_frame_count.
"""

from .errors import MotionDataError

MIN_FRAME_TIME = 1e-6
MAX_FRAME_TIME = 10.0
FPS_RANGE = (1.0 / MAX_FRAME_TIME, 1.0 / MIN_FRAME_TIME)  # frames per second: 0.1 to 1e6
MAX_VALUE = 1e9
MAX_FRAMES = 100_000
MAX_FILE_BYTES = 1 << 30


def check_frame_count(count: float, what: str) -> None:
    """Refuse (MotionDataError, exit 65) a frame count above MAX_FRAMES, or NaN, that ``what`` would make."""
    if not count <= MAX_FRAMES:
        raise MotionDataError(f"{what} would make {count:.4g} frames, more than the limit of {MAX_FRAMES:,}")
