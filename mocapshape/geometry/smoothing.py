"""The analysis curve: a low-pass filter on the manifold, then resampling to one analysis rate (docs/METHOD.md
section 7).

Raw capture carries frame-to-frame jitter of a degree or two, which the SRV (a square root of velocities) turns into
a large, frame-rate-dependent share of ``int |q|^2``. Distances and warps are therefore computed on a filtered curve
sampled at one rate, whatever the file's.

Filter: a Gaussian on the group, applied in the Lie algebra around each frame (a local reference), one step of the
weighted Frechet mean: ``c_i' = Exp_{c_i}(sum_k g_k Log_{c_i} c_{i+k})``, g a normalized Gaussian of standard
deviation ``sigma`` frames. For R^3 this is the ordinary Gaussian filter; for SO(3) and S^2 it acts on rotation
vectors, never on Euler angles. Past the ends the curve is continued by point reflection through its end frame,
``c_{-k} = Exp_{c_0}(-Log_{c_0} c_k)``, which keeps the end velocity (a plain repeat of the end frame would fake a
stop). ``sigma`` comes from a cutoff frequency f_c (Hz) as the Gaussian's half-power (-3 dB) point:
``sigma = sqrt(ln 2) / (2 pi f_c)`` seconds.

Resampling: after filtering (so without aliasing), geodesic interpolation at the times k / rate seconds from the first
frame, the whole analysis intervals in the duration (:func:`resample`): node times are the file's own times.

Public names: sigma_seconds, low_pass, resample, analysis_curve.
"""

import math

import numpy as np

from ..limits import check_frame_count
from ..memory import CURVE_BYTES, check_memory
from .manifold import Curve, ProductSpace


def sigma_seconds(cutoff_hz: float) -> float:
    """Standard deviation (s) of the Gaussian whose gain is 1/sqrt(2) at ``cutoff_hz``: ``sqrt(ln 2) / (2 pi f)``."""
    return math.sqrt(math.log(2.0)) / (2.0 * math.pi * cutoff_hz)


def low_pass(space: ProductSpace, curve: Curve, sigma_frames: float) -> Curve:
    """The curve filtered by a Gaussian of ``sigma_frames`` frames in the algebra around each frame (see above).

    Vectorized over frames and factors: one Log and one Exp per kernel tap (the kernel spans +-3 sigma).
    """
    frames = curve.frame_count
    if not sigma_frames > 0:
        return curve
    reach = frames - 1 if not math.isfinite(3.0 * sigma_frames) else min(math.ceil(3.0 * sigma_frames), frames - 1)
    if reach < 1:
        return curve
    offsets = np.arange(-reach, reach + 1)
    kernel = np.exp(-0.5 * (offsets / sigma_frames) ** 2)
    kernel /= kernel.sum()
    index = np.arange(frames)
    points = []
    for family, values in zip(space.families, curve.points):
        mean = np.zeros(values.shape[:2] + (3,))
        for offset, weight in zip(offsets, kernel):
            if offset == 0:
                continue
            neighbour = index + offset
            mirrored = np.where(
                neighbour < 0, -neighbour, np.where(neighbour >= frames, 2 * (frames - 1) - neighbour, neighbour)
            )
            step = family.log(values, values[mirrored])
            outside = (neighbour < 0) | (neighbour >= frames)
            if np.any(outside):  # point reflection through the end frame: Log_{c_i} of Exp_{c_e}(-Log_{c_e} c_m)
                end = np.where(neighbour < 0, 0, frames - 1)[outside]
                reflected = family.exp(-family.log(values[end], values[mirrored[outside]]), values[end])
                step[outside] = family.log(values[outside], reflected)
            mean += weight * step
        points.append(family.exp(mean, values))
    return Curve(tuple(points))


def resample(space: ProductSpace, curve: Curve, frame_time: float, rate: float) -> Curve:
    """The curve at the times k / ``rate`` seconds from its first frame, k = 0 .. K with K the whole intervals in its
    duration (K = floor(duration * rate), to 0.01% so a rounded frame time such as 0.0083333 does not lose the last
    one; at least the two ends), on the geodesics between frames; ``frame_time`` is the curve's seconds per frame.

    The nodes are at the frames' own times, never a stretch of the duration onto a whole number of intervals: two
    files of one motion at different rates get nodes at the same times (a 30 fps copy of a 120 fps clip, whose last
    frame is up to 3/120 s earlier, is not stretched against it). What lies past the last whole interval (less than
    1 / rate seconds) is left out of the analysis curve."""
    duration = (curve.frame_count - 1) * frame_time
    check_frame_count(duration * rate + 1, f"resampling to {rate:g} Hz")
    check_memory(
        (duration * rate + 1) * max(space.factor_count, 1) * CURVE_BYTES,
        f"the analysis curve of {space.factor_count} factors at {rate:g} Hz",
        by_option=rate != 60.0,  # the default analysis rate: at another, the option asked for it
    )
    intervals = math.floor(duration * rate * (1.0 + 1e-4) + 1e-6)
    if intervals < 1:
        return space.sample(curve, np.array([0.0, curve.frame_count - 1.0]))
    return space.sample(curve, np.minimum(np.arange(intervals + 1) / (rate * frame_time), curve.frame_count - 1))


def analysis_curve(space: ProductSpace, curve: Curve, frame_time: float, *, rate: float, cutoff: float) -> Curve:
    """Filter at ``cutoff`` Hz (0: no filter) and resample to ``rate`` Hz (0: keep the frames).

    The filter runs on the finer of the two grids: a file sampled more slowly than the analysis rate is first
    resampled on its geodesics, whose kinks at the file's frames the filter then smooths; a faster file is filtered
    first, so that nothing above the cutoff is aliased by the resampling.
    """
    upsample = rate > 0 and rate * frame_time > 1.0 + 1e-9
    if upsample:
        duration = (curve.frame_count - 1) * frame_time
        curve = resample(space, curve, frame_time, rate)
        frame_time = min(1.0 / rate, duration)  # the node spacing (a motion shorter than one interval: its two ends)
    if cutoff > 0:
        curve = low_pass(space, curve, sigma_seconds(cutoff) / frame_time)
    if rate > 0 and not upsample:
        curve = resample(space, curve, frame_time, rate)
    return curve
