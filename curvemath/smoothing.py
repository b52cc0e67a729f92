"""Zero-phase low-pass smoothing of rotation tracks: numpy only (no bpy, no scipy).

- :func:`butterworth_sos`: the digital Butterworth low-pass that ``scipy.signal.butter(order, cutoff,
  fs=rate, output='sos')`` designs (analog prototype, pre-warped cutoff, bilinear transform), as
  second-order sections, which stay accurate where one high-order polynomial would not;
- :func:`filtfilt`: that filter run forwards then backwards (zero phase, the magnitude squared), with
  the odd extension at both ends and the steady-state initial conditions ``scipy.signal.sosfiltfilt``
  uses, so that the ends do not ring. Batch-first: many tracks at once, each section over blocks of
  samples as matrix products (a loop over blocks, not samples);
- :func:`smooth_rotations`: the rotation itself filtered, not its channels: each track made continuous
  in sign, its quaternion filtered and normalized again (on a single axis this is the filter of the
  angle), then pulled back toward the original where it would move further than a cap, and blended
  into pinned frames, both with smooth weights (no kink).
"""

import numpy as np

from .. import rotmath

#: The smallest distance, in frames, over which the result is blended back into a pinned frame.
MIN_PIN_BLEND_FRAMES = 2


def butterworth_sos(order, cutoff_hz, rate_hz):
    """Second-order sections of a digital Butterworth low-pass filter.

    Parameters
    ----------
    order : int
        1 or more.
    cutoff_hz : float
        The -3 dB frequency of one pass, below the Nyquist frequency ``rate_hz / 2``.
    rate_hz : float
        Samples per second (a scene's frames per second).

    Returns
    -------
    ndarray, shape (ceil(order / 2), 6)
        Each row (b0, b1, b2, 1, a1, a2), as ``scipy.signal.butter(..., output='sos')`` gives.
    """
    order = int(order)
    if order < 1:
        raise ValueError(f"the filter order must be 1 or more, got {order}")
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f"the frame rate must be a positive number, got {rate_hz}")
    if not (np.isfinite(cutoff_hz) and 0 < cutoff_hz < rate_hz / 2):
        raise ValueError(f"the cutoff must be between 0 and half the frame rate ({rate_hz / 2:g} Hz), "
                         f"got {cutoff_hz} Hz")
    # The analog prototype's poles on the left half of the unit circle, scaled to the pre-warped cutoff
    # (with fs = 2, as scipy normalizes), then mapped by the bilinear transform; every zero goes to -1.
    warped = 4.0 * np.tan(np.pi * (cutoff_hz / (rate_hz / 2)) / 2.0)
    analog = warped * -np.exp(1j * np.pi * np.arange(-order + 1, order, 2) / (2 * order))
    poles = (4.0 + analog) / (4.0 - analog)
    gain = float(np.real(warped ** order / np.prod(4.0 - analog)))
    upper = poles[poles.imag > 1e-12]  # one of each conjugate pair
    real = poles[np.abs(poles.imag) <= 1e-12].real
    sections = [[1.0, 2.0, 1.0, 1.0, -2.0 * p.real, abs(p) ** 2] for p in upper[np.argsort(-np.abs(upper))]]
    if len(real):
        sections.append([1.0, 1.0, 0.0, 1.0, -real[0], 0.0])
    sos = np.array(sections[::-1], dtype=np.float64)  # the section nearest the unit circle last
    sos[0, :3] *= gain
    return sos


def _steady_state(sos):
    """Each section's state, shape (S, 2), for a unit step that has always been at its input: what
    ``scipy.signal.sosfilt_zi`` gives (each section scaled by the gain of those before it at 0 Hz)."""
    b0, b1, b2, _, a1, a2 = sos.T
    forced1, forced2 = b1 - a1 * b0, b2 - a2 * b0
    first = (forced1 + forced2) / (1.0 + a1 + a2)
    state = np.stack([first, forced2 - a2 * first], axis=-1)
    gain_before = np.concatenate([[1.0], np.cumprod(sos[:-1, :3].sum(axis=1) / sos[:-1, 3:].sum(axis=1))])
    return state * gain_before[:, None]


#: Samples per block of :func:`_sosfilt`: the loop from block to block is this many times shorter than one
#: over samples, and a block's matrices (BLOCK x BLOCK) stay small.
_BLOCK = 32


def _block_matrices(section, length):
    """One second-order section (b0, b1, b2, 1, a1, a2) over blocks of `length` samples, as matrices.

    In direct form II transposed the section is the state-space system s' = A s + B x, y = s[0] + b0 x,
    with A = [[-a1, 1], [-a2, 0]] and B = (b1 - a1 b0, b2 - a2 b0). Over a block, with s its start state:

    Returns
    -------
    carry : (2, 2)
        A^length: the next block's start state is ``carry @ s + feed @ x``.
    observed : (length, 2)
        Row l is C A^l: what the start state adds to the l-th output.
    response : (length, length)
        The block's inputs to its outputs: the impulse response (b0, C B, C A B, ...) below the diagonal.
    feed : (2, length)
        Column m is A^(length - 1 - m) B.
    """
    b0, b1, b2, _, a1, a2 = section
    transition = np.array([[-a1, 1.0], [-a2, 0.0]])
    drive = np.array([b1 - a1 * b0, b2 - a2 * b0])
    powers = np.empty((length + 1, 2, 2))
    powers[0] = np.eye(2)
    for power in range(length):
        powers[power + 1] = transition @ powers[power]
    impulse = np.concatenate([[b0], powers[:length - 1, 0] @ drive])
    lag = np.arange(length)[:, None] - np.arange(length)[None, :]
    response = np.where(lag >= 0, impulse[np.clip(lag, 0, None)], 0.0)
    feed = (powers[length - 1::-1] @ drive).T
    return powers[length], powers[:length, 0], response, feed


def _sosfilt(sos, x, state):
    """`x` (T, M) through every section in turn, each from its start state (state (S, 2, M)): scipy's
    ``sosfilt`` with ``zi``, all tracks at once.

    Each section runs over blocks of :data:`_BLOCK` samples: a block's outputs are its start state seen
    through the section plus its inputs through the impulse response (one matrix product for every
    block), so only the start states are carried from block to block in a loop (exact: the same sums)."""
    count = len(x)
    blocks = -(-count // _BLOCK)
    signal = x
    for section, start in zip(sos, state):
        carry, observed, response, feed = _block_matrices(section, _BLOCK)
        padded = np.zeros((blocks * _BLOCK, signal.shape[1]))
        padded[:count] = signal
        inputs = padded.reshape(blocks, _BLOCK, -1)  # (blocks, L, M)
        fed = feed @ inputs  # (blocks, 2, M): each block's inputs' share of the next start state
        starts = np.empty((blocks, 2, signal.shape[1]))
        starts[0] = start
        for block in range(1, blocks):
            starts[block] = carry @ starts[block - 1] + fed[block - 1]
        signal = (response @ inputs + observed @ starts).reshape(blocks * _BLOCK, -1)[:count]
    return signal


def pad_length(sos):
    """The samples each end is extended by: scipy's default for ``sosfiltfilt`` (3 * (2 S + 1), less the
    trailing zeros of a first-order section)."""
    trailing = min(int((sos[:, 2] == 0).sum()), int((sos[:, 5] == 0).sum()))
    return 3 * (2 * len(sos) + 1 - trailing)


def filtfilt(sos, x):
    """`x` filtered forwards then backwards by `sos` along the first axis: ``scipy.signal.sosfiltfilt``.

    Parameters
    ----------
    sos : ndarray, shape (S, 6)
        From :func:`butterworth_sos`.
    x : array_like, shape (T, ...)
        Time along the first axis; T must exceed :func:`pad_length`.

    Returns
    -------
    ndarray, shape (T, ...)
    """
    sos = np.asarray(sos, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    pad = pad_length(sos)
    if len(x) <= pad:
        raise ValueError(f"a track of {len(x)} samples is too short for this filter: it needs more than {pad}")
    flat = x.reshape(len(x), -1)
    extended = np.concatenate([2 * flat[:1] - flat[pad:0:-1], flat, 2 * flat[-1:] - flat[-2:-pad - 2:-1]])
    steady = _steady_state(sos)[:, :, None]
    forward = _sosfilt(sos, extended, steady * extended[0])
    backward = _sosfilt(sos, forward[::-1], steady * forward[-1])[::-1]
    return backward[pad:len(backward) - pad].reshape(x.shape)


def _eroded(weights, half):
    """The least weight within `half` samples of each (T, M): a running minimum."""
    padded = np.pad(weights, ((half, half), (0, 0)), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1, axis=0)
    return windows.min(axis=-1)


def _box_mean(weights, half):
    """The mean of the weights within `half` samples of each (T, M)."""
    padded = np.pad(weights, ((half, half), (0, 0)), mode="edge")
    total = np.cumsum(np.concatenate([np.zeros((1,) + padded.shape[1:]), padded]), axis=0)
    return (total[2 * half + 1:] - total[:-2 * half - 1]) / (2 * half + 1)


def capped_weights(deviation_deg, cap_deg, half):
    """How far toward the filtered track each sample may go, (T, M) in [0, 1], so that no sample moves
    further than `cap_deg` from the original and the weight changes smoothly.

    The largest weight that keeps a sample within the cap is cap / deviation; its running minimum over
    2 `half` samples each way, averaged twice over `half` each way, never exceeds it anywhere (each
    average is of minima over windows that contain the sample) and is continuous with a continuous slope.
    """
    deviation = np.asarray(deviation_deg, dtype=np.float64)
    allowed = np.where(deviation > cap_deg, cap_deg / np.maximum(deviation, 1e-300), 1.0)
    if half < 1 or allowed.min() >= 1.0:
        return allowed
    return _box_mean(_box_mean(_eroded(allowed, 2 * half), half), half)


def pin_weights(frames, pinned_frames, blend_frames):
    """(T,) weights in [0, 1]: 0 at each pinned frame, rising to 1 `blend_frames` away along a
    smoothstep (flat at both ends, so that the motion meets a pinned pose without a kink)."""
    frames = np.asarray(frames, dtype=np.float64)
    pinned = np.sort(np.asarray(pinned_frames, dtype=np.float64).reshape(-1))
    if not len(pinned):
        return np.ones(len(frames))
    right = np.clip(np.searchsorted(pinned, frames), 0, len(pinned) - 1)
    left = np.clip(right - 1, 0, len(pinned) - 1)
    distance = np.minimum(np.abs(frames - pinned[left]), np.abs(frames - pinned[right]))
    s = np.clip(distance / max(blend_frames, 1e-9), 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def smooth_rotations(q, rate_hz, cutoff_hz, order=2, cap_deg=None, pinned=None, frames=None):
    """The rotation tracks `q` low-passed as rotations, within a cap of the original and kept at pins.

    Parameters
    ----------
    q : array_like, shape (T, M, 4)
        Unit quaternions (w, x, y, z) on every frame, time first, M tracks; either sign.
    rate_hz, cutoff_hz, order
        The Butterworth filter (:func:`butterworth_sos`), run forwards and backwards.
    cap_deg : float, optional
        No sample moves further than this from the original.
    pinned : array_like of bool, shape (T,) or (T, M), optional
        Samples that keep the original exactly; the result blends into them over about a period of the
        cutoff, flat at the pin.
    frames : array_like, shape (T,), optional
        The samples' frames (every frame: ``arange(T)`` by default), for the blend distances.

    Returns
    -------
    ndarray, shape (T, M, 4)
        Unit quaternions, in the sign of the originals sample by sample (so that writing them back
        adds no sign flip that the original does not have).
    """
    q = np.asarray(q, dtype=np.float64)
    count = len(q)
    frames = np.arange(count, dtype=np.float64) if frames is None else np.asarray(frames, dtype=np.float64)
    continuous = rotmath.quaternion_continuous(q)[0]
    filtered = filtfilt(butterworth_sos(order, cutoff_hz, rate_hz), continuous)
    filtered /= np.linalg.norm(filtered, axis=-1, keepdims=True)
    period = rate_hz / cutoff_hz  # frames per period of the cutoff
    weights = np.ones(q.shape[:2])
    if pinned is not None:
        pinned = np.broadcast_to(np.asarray(pinned, dtype=bool).reshape(count, -1), q.shape[:2])
        for track in range(q.shape[1]):
            weights[:, track] = pin_weights(frames, frames[pinned[:, track]],
                                            max(MIN_PIN_BLEND_FRAMES, period))
    if cap_deg is not None:
        deviation = rotmath.unit_angle_between(continuous, filtered)
        weights = np.minimum(weights, 1.0) * capped_weights(deviation * weights, cap_deg,
                                                            max(1, int(round(period / 4))))
    blended = rotmath.slerp(continuous, filtered, weights)
    if pinned is not None:
        blended[pinned] = continuous[pinned]
    same_sign = np.sum(blended * q, axis=-1, keepdims=True) >= 0
    return np.where(same_sign, blended, -blended)


def angular_acceleration_rms(q, per_track=False):
    """The root mean square of the frame-to-frame change of angular velocity, degrees per frame squared.

    Parameters
    ----------
    q : array_like, shape (T, ..., 4)
        Unit quaternions on consecutive frames (either sign), T >= 3.
    per_track : bool
        One figure per track (over its frames) instead of one over them all.

    Returns
    -------
    float, or ndarray of shape (...) with `per_track`
        Over every track and frame: the velocity is each frame's turn to the next as a rotation vector
        in the rotating frame (the short way), the acceleration its change from one frame to the next.
    """
    q = np.asarray(q, dtype=np.float64)
    conjugate = q[:-1] * np.array([1.0, -1.0, -1.0, -1.0])
    step = rotmath.quaternion_multiply(conjugate, q[1:])
    step = np.where(step[..., :1] < 0, -step, step)
    vector = step[..., 1:]
    sine = np.linalg.norm(vector, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sine, step[..., :1])
    velocity = np.degrees(np.where(sine > 1e-15, vector * angle / np.maximum(sine, 1e-300), 2.0 * vector))
    squared = np.sum(np.diff(velocity, axis=0) ** 2, axis=-1)
    return np.sqrt(np.mean(squared, axis=0)) if per_track else float(np.sqrt(np.mean(squared)))


#: The damping of :func:`values_near` (radians): how far one step may move along a direction that barely
#: turns the rotation (the trade of the first and last Euler angle near gimbal lock).
NEAR_VALUES_DAMPING = 0.05
NEAR_VALUES_STEPS = 3


def _rotation_vectors(q):
    """Rotation vectors (..., 3), radians, of unit quaternions (..., 4), the short way."""
    q = np.where(q[..., :1] < 0, -q, q)
    sine = np.linalg.norm(q[..., 1:], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sine, q[..., :1])
    return np.where(sine > 1e-12, q[..., 1:] * angle / np.maximum(sine, 1e-300), 2.0 * q[..., 1:])


_CONJUGATE = np.array([1.0, -1.0, -1.0, -1.0])


def _euler_step(values, residual, mode, damping):
    """The damped Gauss-Newton step (..., 3) of Euler angles `values` (..., 3) in `mode` toward the turn
    `residual` (..., 3, fixed frame), in closed form. With R = R_k R_j R_i (i applied first) a radian of the
    last angle turns about e_k, of the middle one about R_k e_j, of the first about R_k R_j e_i: unit
    columns, the middle one perpendicular to the others, which meet at a cosine of -parity sin(middle);
    so the normal equations are the middle angle's alone and a 2 x 2 system of the first and last."""
    (i, j, k), parity = rotmath.euler_axes(mode)
    last, middle = values[..., k], values[..., j]
    r_i, r_j, r_k = residual[..., i], residual[..., j], residual[..., k]
    cos_last, sin_last = np.cos(last), np.sin(last)
    # The residual in the frame turned back about e_k (R_k^T r), then projected on each column.
    back_i = r_i * cos_last + parity * r_j * sin_last
    on_middle = r_j * cos_last - parity * r_i * sin_last
    coupling = -parity * np.sin(middle)  # the first column's cosine with the last
    on_first = np.cos(middle) * back_i + coupling * r_k
    diagonal = 1.0 + damping ** 2
    determinant = diagonal * diagonal - coupling * coupling
    step = np.empty_like(values)
    step[..., i] = (diagonal * on_first - coupling * r_k) / determinant
    step[..., k] = (diagonal * r_k - coupling * on_first) / determinant
    step[..., j] = on_middle / diagonal
    return step


def _solved_step(jacobian, residual, damping):
    """The damped Gauss-Newton step (..., C) for a Jacobian (..., 3, C) and a residual (..., 3)."""
    transposed = np.swapaxes(jacobian, -1, -2)
    normal = transposed @ jacobian + damping ** 2 * np.eye(jacobian.shape[-1])
    return np.linalg.solve(normal, (transposed @ residual[..., None]))[..., 0]


def _finite_difference_turns(values, now, mode, step=1e-6):
    """The Jacobian (..., 3, C) of the rotation of stored values (axis-angle) by finite differences: the turn
    from `now`, their unit quaternions, per unit change of each value."""
    identity = np.eye(values.shape[-1])
    conjugate = now * _CONJUGATE
    return np.stack([_rotation_vectors(rotmath.quaternion_multiply(
        rotmath.to_quaternion(values + step * identity[c], mode), conjugate)) / step
        for c in range(values.shape[-1])], axis=-1)


def values_near(q, reference, mode):
    """Stored values in `mode` (Euler or axis-angle) of the rotations `q`, each moved as little as it can
    from its `reference` value: the reference's branch and turns are kept, so a track of references that
    is continuous (or wraps, or turns) gives a track that is (does, turns) alike, through gimbal lock too.

    Damped Gauss-Newton steps on the values (:data:`NEAR_VALUES_STEPS`, damping
    :data:`NEAR_VALUES_DAMPING`): where a direction barely turns the rotation (near gimbal lock) a step
    moves little along it, so the result may stop short of `q` there by a fraction of the way from the
    reference; the caller measures what it plays.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Unit quaternions.
    reference : array_like, shape (..., C)
        Stored values, 3 Euler angles or (angle, x, y, z).
    mode : str
        An Euler order or 'AXIS_ANGLE'.

    Returns
    -------
    ndarray, shape (..., C)
    """
    q = np.asarray(q, dtype=np.float64)
    values = np.array(reference, dtype=np.float64)
    for _ in range(NEAR_VALUES_STEPS):
        now = rotmath.to_quaternion(values, mode)
        residual = _rotation_vectors(rotmath.quaternion_multiply(q, now * _CONJUGATE))  # (..., 3)
        if mode == "AXIS_ANGLE":
            values = values + _solved_step(_finite_difference_turns(values, now, mode), residual,
                                           NEAR_VALUES_DAMPING)
        else:
            values = values + _euler_step(values, residual, mode, NEAR_VALUES_DAMPING)
    return values
