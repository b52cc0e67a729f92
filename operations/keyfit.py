"""Keys fitted to a sampled rotation track in memory: :class:`KeyFit`, the planner of simplify and of the
visual bake (Bezier keys with slopes fitted to the track, added where the fit strays beyond a tolerance,
then every key not needed dropped)."""

from __future__ import annotations

import numpy as np

from .. import animio, rotmath
from ..curvemath import keyplan
from .conversion import bezier_channels

# Each pass adds at most one key per interval beyond the tolerance: the key count can double per pass.
_MAX_REFINEMENT_PASSES = 40
# Rounds of dropping every other key that is not needed (each round can halve the keys).
_MAX_DROP_ROUNDS = 8
# Euler deviations are estimated to first order (``rotmath.euler_small_turn``) only where the estimate
# plus its bound on what it leaves out stays below this share of the tolerance, and the angles changed
# by less than this many radians in all (third-order terms negligible): those samples hold the
# tolerance whatever the exact angle. Every other sample is measured exactly.
_ESTIMATED_SHARE = 0.8
_ESTIMATED_CHANGE = 0.1
_BEZIER = animio.INTERPOLATION_VALUES["BEZIER"]
_CONSTANT = animio.INTERPOLATION_VALUES["CONSTANT"]


class KeyFit:
    """Keys for targets of one mode sampled on the same frames, planned together in memory.

    Per sample and target: the track the keys follow (stored values in the targets' mode), its
    rotation (unit quaternions) and its slopes on each side. Keys go where :meth:`run` finds them
    needed; each job says where to start, which keys must stay and its tolerance (simplify's and the
    visual bake's own job classes). Shared by simplify and ``visualbake``.

    Parameters
    ----------
    jobs : list, length B
        Objects with ``key_index``, ``protected``, ``is_key_sample``, ``tolerance_deg``,
        ``linear_extrapolation`` and ``start_keys()``.
    mode : str
    frames : ndarray, shape (N,)
    track : ndarray, shape (N, B, C)
    left, right : ndarray, shape (N, B, C)
        The track's slopes on each side of every sample (equal where it is smooth: ``keyplan.key_slopes``).
    interpolation : list of ndarray of int32, shape (N,)
        Per job, the interpolation a key at each sample gets (CONSTANT holds, else BEZIER).
    current : ndarray, shape (B, C)
        The values of channels no curve animates.
    animating : list of tuples of int
        Per job, the channels its curves animate (the others are not written).
    """

    def __init__(self, jobs, mode, frames, track, left, right, interpolation, current, animating):
        self.jobs, self.mode, self.frames, self.track = jobs, mode, frames, track
        shape = track.shape
        self.before = rotmath.as_quaternions(animio.normalize_rotation(track.reshape(-1, shape[-1]), mode)
                                              .reshape(shape), mode)
        self.left, self.right = left, right
        self.smooth = left == right
        self.interpolation, self.current, self.animating = interpolation, current, animating

    @classmethod
    def from_sources(cls, jobs):
        """The plan of simplify's jobs: the track is each original's curves (``job.source``)."""
        mode, frames = jobs[0].from_mode, jobs[0].frames
        sources = animio.RotationSourceGroup([job.source for job in jobs])
        if all(hasattr(job, "stored") for job in jobs):  # (N, B, C), as stored: simplify's samples
            track = np.stack([job.stored if job.stored is not None and len(job.stored) == len(frames)
                              else job.source.evaluate(frames, normalize=False) for job in jobs], axis=1)
        else:
            track = sources.evaluate(frames, normalize=False)
        # Inside a segment every curve is smooth: its slope is the track's own derivative. At a key a
        # curve may have a kink: each side's slope from Blender's values just before and after it.
        left = keyplan.track_derivative(frames, track)
        right = left.copy()
        keys = np.flatnonzero(np.logical_or.reduce([job.is_key_sample for job in jobs]))
        before_frames, after_frames, step_before, step_after = keyplan.offset_frames(frames[keys])
        around = sources.evaluate(np.concatenate([before_frames, after_frames]), normalize=False)
        flat = (len(keys), -1)
        key_left, key_right = keyplan.key_slopes(
            track[keys].reshape(flat), around[:len(keys)].reshape(flat), around[len(keys):].reshape(flat),
            step_before, step_after, *keyplan.side_bends(frames, track.reshape(len(frames), -1), keys))
        left[keys], right[keys] = key_left.reshape(track[keys].shape), key_right.reshape(track[keys].shape)
        interpolation = [np.where(job.source.keys.interpolation_at(frames) == _CONSTANT,
                                  _CONSTANT, _BEZIER).astype(np.int32) for job in jobs]
        return cls(jobs, mode, frames, track, left, right, interpolation,
                   np.stack([job.source.current for job in jobs]), [job.source.animating for job in jobs])

    def slopes(self, b, key_index):
        """Target `b`'s slopes at keys on sample `key_index`, fitted to the original between them."""
        left, right = self.left[key_index, b], self.right[key_index, b]
        return keyplan.fitted_slopes(self.frames, key_index, self.track[:, b], left, right, self.smooth[key_index, b])

    def channels(self, b, key_index, slopes=None):
        """Target `b`'s curves keyed at sample `key_index`: CurveKeys per channel (None if not animated);
        `slopes` are its :meth:`slopes` there when worked out already (:meth:`all_slopes`)."""
        keys = bezier_channels(self.frames[key_index], self.track[key_index, b],
                               *(slopes or self.slopes(b, key_index)), self.interpolation[b][key_index])
        return [keys[i] if i in self.animating[b] else None for i in range(len(keys))]

    def deviation(self, members, key_indices):
        """(N, M): the angle between the original and the curves keyed at `key_indices`, per member.

        Evaluated as the cubic Hermite segments the Bezier keys are (``keyplan.fitted_track``); the
        written curves are measured as Blender plays them afterwards.
        """
        values = np.empty((len(self.frames), len(members), self.track.shape[-1]))
        for m, (b, key_index) in enumerate(zip(members, key_indices)):
            values[:, m] = keyplan.fitted_track(
                self.frames, key_index, self.track[:, b], self.left[key_index, b], self.right[key_index, b],
                self.smooth[key_index, b], constant=self.interpolation[b][key_index] == _CONSTANT,
                linear_extrapolation=self.jobs[b].linear_extrapolation)[2]
            missing = [i for i in range(values.shape[-1]) if i not in self.animating[b]]
            values[:, m, missing] = self.current[b, missing]
        shape = values.shape
        after = rotmath.as_quaternions(animio.normalize_rotation(values.reshape(-1, shape[-1]), self.mode)
                                        .reshape(shape), self.mode)
        deviation = rotmath.unit_angle_between(self.before[:, members], after)
        return np.where(np.isfinite(deviation), deviation, np.inf)

    def run(self, members):
        """Plan the keys of `members` (indices into the jobs), each within its job's tolerance.

        Keys are added until every interval holds the tolerance, then every other key is dropped
        where it is not needed; a key dropped changes its neighbours' fitted slopes a little, so the
        refinement runs once more at the end. All the jobs are worked on as one chain of samples
        (target after target), so that each step is a few array operations for all of them; after the
        first evaluation, each step evaluates only the segments whose curves its keys changed.
        """
        chain = self._chain()
        count = len(self.frames)
        members = sorted(set(members))
        keys = np.concatenate([job.key_index + b * count for b, job in enumerate(self.jobs)])
        fixed = np.zeros(len(chain.frames), dtype=bool)  # keys that stay
        tolerance = np.empty(len(chain.frames))
        for b, job in enumerate(self.jobs):
            if b in members:
                fixed[job.protected + b * count] = True
                tolerance[b * count:(b + 1) * count] = job.tolerance_deg
            else:  # planned already: its keys stay and its deviation does not count
                fixed[job.key_index + b * count] = True
                tolerance[b * count:(b + 1) * count] = np.inf
        keys, ratio, moving = self._hold_still_jobs(keys, tolerance, members)
        # (B * N,): the deviation over the tolerance, worked out for the keys planned so far.
        if moving:
            ratio = np.maximum(ratio, self._envelope(keys, moving, tolerance) / tolerance)
        blocks = np.asarray(moving, dtype=np.int64)
        region = (blocks[:, None] * count + np.arange(count)[None, :]).reshape(-1)
        keys = self._refine(keys, ratio, tolerance, region)
        # Dropping: a key tried and needed stays out of the next tries until a key near it changes.
        needed = np.zeros(len(chain.frames), dtype=bool)
        touched = np.zeros(len(chain.frames), dtype=bool)
        for _ in range(_MAX_DROP_ROUNDS):  # until a round takes out less than one key in 300
            dropped = 0
            for parity in (1, 0):
                keys, gone = self._drop_keys(keys, ratio, fixed | needed, tolerance, parity, needed, touched)
                dropped += gone
            if dropped * 300 < len(keys):
                break
        keys = self._refine(keys, ratio, tolerance, np.flatnonzero(touched))
        for b, job in enumerate(self.jobs):
            if b in members:
                job.key_index = keys[(keys >= b * count) & (keys < (b + 1) * count)] - b * count
        self._planned = (keys, ratio * np.where(np.isfinite(tolerance), tolerance, 0.0), set(members))

    def planned_envelope(self, b):
        """(N,): the deviation envelope (degrees) of job `b`'s keys as the last :meth:`run` planned them
        (what :meth:`deviation` and ``keyplan.deviation_envelope`` give), or None if it did not."""
        planned = getattr(self, "_planned", None)
        count = len(self.frames)
        if planned is None or b not in planned[2]:
            return None
        keys, envelope, _ = planned
        if not np.array_equal(keys[(keys >= b * count) & (keys < (b + 1) * count)] - b * count, self.jobs[b].key_index):
            return None
        if self.mode in rotmath.EULER_ORDERS:  # (the plan holds estimates where they are well within it)
            return keyplan.deviation_envelope(self.frames, self.deviation([b], [self.jobs[b].key_index]))[:, 0]
        return envelope[b * count:(b + 1) * count]

    def all_slopes(self, members, key_indices):
        """{b: (left, right)}: :meth:`slopes` of several jobs, worked out in one pass over the chain."""
        chain, count = self._chain(), len(self.frames)
        members = list(members)
        keys = np.concatenate([np.asarray(k) + b * count for b, k in zip(members, key_indices)])
        order = np.argsort(keys, kind="stable")
        keys = keys[order]
        blocks = np.asarray(members, dtype=np.int64)
        samples = (np.sort(blocks)[:, None] * count + np.arange(count)[None, :]).reshape(-1)
        local = np.searchsorted(samples, keys)
        left, right = keyplan.fitted_slopes(np.take(chain.frames, samples), local, np.take(chain.track, samples, axis=0),
                                            np.take(chain.left, keys, axis=0), np.take(chain.right, keys, axis=0),
                                            np.take(chain.smooth, keys, axis=0))
        job_of = keys // count
        return {b: (left[job_of == b], right[job_of == b]) for b in members}

    def _chain(self):
        """The jobs' samples one after another, as one track (each job's first and last samples are
        keys: nothing is evaluated across the seam between two jobs)."""
        if getattr(self, "_chained", None) is not None:
            return self._chained
        jobs, frames = self.jobs, self.frames
        count, width = len(frames), self.track.shape[-1]
        if len(jobs) > 1 and not all(np.isin([0, count - 1], job.protected).all() for job in jobs):
            raise ValueError("jobs planned together must keep their first and last samples")

        def chained(array):  # (N, B, ...) -> (B * N, ...)
            return np.swapaxes(array, 0, 1).reshape((-1,) + array.shape[2:])

        boundary = np.zeros(len(jobs) * count, dtype=bool)
        boundary[0::count] = boundary[count - 1::count] = True
        animating = np.zeros((len(jobs), width), dtype=bool)
        for b, channels in enumerate(self.animating):
            animating[b, list(channels)] = True

        class Chain:
            pass

        chain = Chain()
        span = frames[-1] - frames[0] + 1.0
        chain.frames = (frames[None, :] + span * np.arange(len(jobs))[:, None]).reshape(-1)
        chain.track, chain.before = chained(self.track), chained(self.before)
        chain.left, chain.right = chained(self.left), chained(self.right)
        chain.smooth = chained(self.smooth) & ~boundary[:, None]  # no tangent across a seam
        chain.constant = np.concatenate(self.interpolation) == _CONSTANT
        chain.is_key_sample = np.concatenate([job.is_key_sample for job in jobs])
        chain.animating = np.repeat(animating, count, axis=0)
        chain.all_animating = bool(animating.all())
        chain.current = np.repeat(self.current, count, axis=0)
        chain.linear_extrapolation = len(jobs) == 1 and jobs[0].linear_extrapolation
        self._chained = chain
        return chain

    def _hold_still_jobs(self, keys, tolerance, members):
        """Jobs whose rotation hardly moves are tried with their kept keys alone (else dropping would
        halve their keys round after round, each round evaluating the whole job). Returns (keys, the
        ratio of those that hold, the other members)."""
        chain, count = self._chain(), len(self.frames)
        ratio = np.zeros(len(chain.frames))
        if chain.linear_extrapolation or not members:
            return keys, ratio, members
        blocks = np.asarray(members, dtype=np.int64)
        before = chain.before.reshape(len(self.jobs), count, -1)[blocks]
        spread = rotmath.unit_angle_between(before, before[:, :1]).max(axis=1)
        limit = np.array([2.0 * self.jobs[b].tolerance_deg for b in members])
        still = blocks[spread <= limit]
        if not len(still):
            return keys, ratio, members
        job_of = keys // count
        trial = np.concatenate([keys[~np.isin(job_of, still)]] + [self.jobs[b].protected + b * count for b in still])
        trial.sort()
        at = np.searchsorted(trial, still * count)
        last = np.searchsorted(trial, still * count + count - 1)
        samples, values = self._segment_ratio(trial, _ranges(at, last), tolerance)
        worst = np.zeros(len(self.jobs))
        np.maximum.at(worst, samples // count, values)
        holds = still[worst[still] <= 1.0]
        if not len(holds):
            return keys, ratio, members
        keys = np.union1d(keys[~np.isin(job_of, holds)], np.concatenate([self.jobs[b].protected + b * count for b in holds]))
        mine = np.isin(samples // count, holds)
        ratio[samples[mine]] = values[mine]
        return keys, ratio, [b for b in members if b not in set(holds.tolist())]

    def _envelope(self, keys, active, tolerance=None):
        """The deviation envelope (degrees) of the chain keyed at `keys`, shape (B * N,), worked out for
        the jobs in `active` (sorted indices; 0 elsewhere); exact where it may reach `tolerance` (per
        sample: :meth:`_deviation`)."""
        chain, count = self._chain(), len(self.frames)
        if len(active) == len(self.jobs):
            samples, own_keys = slice(None), keys
        else:
            blocks = np.asarray(active, dtype=np.int64)
            samples = (blocks[:, None] * count + np.arange(count)[None, :]).reshape(-1)
            own_keys = keys[np.isin(keys // count, blocks)]
        frames = chain.frames[samples]
        local = np.searchsorted(frames, chain.frames[own_keys]) if isinstance(samples, np.ndarray) else own_keys
        envelope = self._deviation_envelope(samples, own_keys, local, chain.linear_extrapolation, tolerance)
        if not isinstance(samples, np.ndarray):
            return envelope
        full = np.zeros(len(chain.frames))
        full[samples] = envelope
        return full

    def _deviation_envelope(self, samples, own_keys, local, linear_extrapolation=False, tolerance=None):
        """The deviation envelope (degrees) at chain `samples` (sorted) keyed at `own_keys` (chain
        indices, among the samples at positions `local`); exact where it may reach `tolerance` (chain,
        per sample; everywhere without it)."""
        chain = self._chain()
        if isinstance(samples, slice):
            samples = np.arange(len(chain.frames))[samples]

        def at(array, index):  # (np.take gathers rows several times faster than fancy indexing)
            return np.take(array, index, axis=0)

        frames, track = at(chain.frames, samples), at(chain.track, samples)
        _, _, values = keyplan.fitted_track(frames, local, track, at(chain.left, own_keys),
                                            at(chain.right, own_keys), at(chain.smooth, own_keys),
                                            constant=at(chain.constant, own_keys),
                                            linear_extrapolation=linear_extrapolation)
        if not chain.all_animating:
            animating = at(chain.animating, samples)
            values = np.where(animating, values, at(chain.current, samples))
        deviation = self._deviation(samples, values, tolerance, track)
        return keyplan.deviation_envelope(frames, np.where(np.isfinite(deviation), deviation, np.inf))

    def _deviation(self, samples, values, tolerance=None, track=None):
        """(len(samples),): the angle (degrees) between the original at chain `samples` (its `track` there,
        when gathered already) and `values` there. Exact, but for Euler angles where a first-order
        estimate shows them within a share of `tolerance` (degrees, per chain sample) beyond doubt:
        that estimate (:data:`_ESTIMATED_SHARE`)."""
        chain = self._chain()
        if tolerance is None or self.mode not in rotmath.EULER_ORDERS:
            after = rotmath.as_quaternions(animio.normalize_rotation(values, self.mode), self.mode)
            return rotmath.unit_angle_between(np.take(chain.before, samples, axis=0), after)
        change = values - (np.take(chain.track, samples, axis=0) if track is None else track)
        with np.errstate(invalid="ignore"):  # (non-finite values: measured exactly below)
            estimate, bound = rotmath.euler_small_turn(np.take(self._middle_sine(), samples), change, self.mode)
            spread = np.abs(change[:, 0]) + np.abs(change[:, 1]) + np.abs(change[:, 2])
            limit = np.radians(np.take(tolerance, samples))
            sure = (spread < _ESTIMATED_CHANGE) & (estimate + bound < _ESTIMATED_SHARE * limit)
        deviation = np.degrees(estimate)
        exact = np.flatnonzero(~sure)
        if len(exact):
            deviation[exact] = rotmath.unit_angle_between(np.take(chain.before, samples[exact], axis=0),
                                                          rotmath.as_quaternions(values[exact], self.mode))
        return deviation

    def _middle_sine(self):
        """(B * N,): the sine of the chain's middle Euler angle (what ``rotmath.euler_small_turn`` needs)."""
        if getattr(self, "_chain_middle_sine", None) is None:
            middle = rotmath.euler_axes(self.mode)[0][1]
            self._chain_middle_sine = np.sin(self._chain().track[:, middle])
        return self._chain_middle_sine

    def _segment_ratio(self, keys, segments, tolerance):
        """(samples, ratio): the deviation over the tolerance at the samples of `segments` (indices into
        the intervals between `keys`; each from its key to the next, both included), keyed at `keys`.

        A segment's curve depends on the slopes fitted at its two keys, which depend on the segments on
        either side: those are evaluated too (as runs of consecutive segments, one after another; the
        seam between two runs touches only the outer segments, which are not returned).
        """
        last = len(keys) - 2
        segments = np.unique(np.clip(segments, 0, last)) if last >= 0 else np.zeros(0, dtype=np.int64)
        if len(segments) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        padded = np.unique(np.clip(np.concatenate([segments - 1, segments, segments + 1]), 0, last))
        breaks = np.flatnonzero(np.diff(padded) > 1)
        first, final = padded[np.r_[0, breaks + 1]], padded[np.r_[breaks, len(padded) - 1]]
        samples = _ranges(keys[first], keys[final + 1] + 1)
        own_keys = keys[_ranges(first, final + 2)]
        envelope = self._deviation_envelope(samples, own_keys, np.searchsorted(samples, own_keys), tolerance=tolerance)
        segment_of = np.searchsorted(keys, samples, side="right") - 1
        wanted = np.zeros(last + 2, dtype=bool)
        wanted[segments] = True
        inside = wanted[segment_of] | ((keys[segment_of] == samples) & wanted[segment_of - 1])
        samples = samples[inside]
        return samples, envelope[inside] / tolerance[samples]

    def _update(self, keys, ratio, tolerance, segments, touched=None):
        """Work out `ratio` again on `segments` of `keys`; returns the samples updated."""
        samples, values = self._segment_ratio(keys, segments, tolerance)
        ratio[samples] = values
        if touched is not None:
            touched[samples] = True
        return samples

    def _refine(self, keys, ratio, tolerance, region):
        """Add keys until every interval holds its tolerance; `ratio` (the deviation over the tolerance
        per sample, for `keys`) is kept up to date, and only the samples in `region` (sorted, every
        sample whose ratio may be beyond 1) are looked at."""
        for _ in range(_MAX_REFINEMENT_PASSES):
            extra = self._new_keys(keys, ratio, region)
            if not len(extra):
                return keys
            keys = np.union1d(keys, extra)
            # A new key's two segments are fitted anew: the slopes at it and at its neighbours change.
            at = np.searchsorted(keys, extra)
            region = self._update(keys, ratio, tolerance, (at[:, None] + np.arange(-2, 2)).reshape(-1))
        # Intervals still out after every pass: keyed on every sample (the slopes there are the original's).
        bad = _bad_intervals(keys, ratio, region)
        if len(bad):
            keys = np.union1d(keys, _ranges(keys[bad] + 1, keys[bad + 1]))
            at = np.searchsorted(keys, keys[bad])  # (the first keys of those intervals)
            self._update(keys, ratio, tolerance, np.concatenate([at - 2, at - 1, at + 1]))
        return keys

    def _new_keys(self, keys, ratio, region):
        """The samples to key next: in each interval beyond its tolerance (`ratio` > 1 at a sample of
        `region`), the worst of the original's key frames there (keys stay on the frames the animator
        keyed), or the worst sample where the interval holds no original key."""
        bad = _bad_intervals(keys, ratio, region)
        if len(bad) == 0:
            return np.zeros(0, dtype=np.int64)
        # Every sample of the bad intervals (the region holds whole segments; to be sure, all of them).
        samples = _ranges(keys[bad] + 1, keys[bad + 1])
        interval = np.repeat(bad, keys[bad + 1] - keys[bad] - 1)
        values = ratio[samples]
        at_keys = self._chain().is_key_sample[samples]
        # Per interval: original key frames first, then by how far beyond the tolerance.
        order = np.lexsort((-values, ~at_keys, interval))
        first = np.ones(len(order), dtype=bool)
        first[1:] = interval[order[1:]] != interval[order[:-1]]
        return np.sort(samples[order[first]])

    def _drop_keys(self, keys, ratio, blocked, tolerance, parity, needed, touched):
        """Drop every other key (by `parity`) that is not `blocked` and whose two neighbours still hold
        the tolerance without it; returns (keys, how many were dropped). `ratio` is brought up to date
        for the keys returned; keys tried and kept are marked `needed`, and keys near a dropped one
        unmarked (their neighbours changed).

        Removing a key changes mostly the segment between its neighbours, so keys that are not
        neighbours are tried together and each is judged on its own merged interval (the neighbours'
        fitted slopes move a little too: :meth:`run` refines once more afterwards).
        """
        removable = (np.arange(len(keys)) % 2 == parity) & ~blocked[keys]
        removable[[0, -1]] = False
        if not removable.any():
            return keys, 0
        candidates = np.flatnonzero(removable)
        kept = keys[~removable]
        lo, hi = keys[candidates - 1], keys[candidates + 1]
        merged = np.searchsorted(kept, lo)  # the interval of `kept` from lo to hi
        samples, trial = self._segment_ratio(kept, merged, tolerance)
        # The worst of each merged interval [lo, hi]: a maximum over each slice, in one call.
        bounds = np.column_stack([np.searchsorted(samples, lo), np.searchsorted(samples, hi) + 1]).reshape(-1)
        worst = np.maximum.reduceat(np.append(trial, -np.inf), bounds)[::2]
        stay = keys[candidates[worst > 1.0]]
        needed[stay] = True
        drop = candidates[worst <= 1.0]
        if not len(drop):
            return keys, 0
        gone = keys[drop]
        keys = np.delete(keys, drop)
        merged = np.searchsorted(keys, gone) - 1
        changed = np.unique(np.clip(np.concatenate([merged - 1, merged, merged + 1]), 0, len(keys) - 2))
        # A segment's curve depends on its keys and one more on each side: where none of those four is
        # a key that stayed, the trial (every candidate out) had the keys there are now.
        at = np.searchsorted(keys, stay)
        stale = np.isin(changed, (at[:, None] + np.arange(-2, 2)).reshape(-1)) | ~np.isin(changed, merged)
        self._update(keys, ratio, tolerance, changed[stale], touched)
        same = _ranges(keys[changed[~stale]], keys[changed[~stale] + 1] + 1)
        ratio[same] = trial[np.searchsorted(samples, same)]
        touched[same] = True
        near = np.clip((merged[:, None] + np.arange(-2, 4)).reshape(-1), 0, len(keys) - 1)
        needed[keys[near]] = False
        return keys, len(drop)


def _bad_intervals(keys, ratio, region):
    """The intervals (indices of the keys before them) holding a sample of `region` beyond the tolerance
    (`ratio` > 1) that is not a key. Samples outside the keys (linear extrapolation along the original's
    own end slopes) are not keyed."""
    interval = np.searchsorted(keys, region, side="right") - 1
    between = (interval >= 0) & (interval < len(keys) - 1)
    bad = between & (ratio[region] > 1.0)
    bad[bad] = keys[interval[bad]] != region[bad]
    return np.unique(interval[bad])


def _ranges(starts, stops):
    """The integers of every range [start, stop), one range after another."""
    starts, stops = np.asarray(starts, dtype=np.int64), np.asarray(stops, dtype=np.int64)
    lengths = np.maximum(stops - starts, 0)
    if len(lengths) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.repeat(starts - (np.cumsum(lengths) - lengths), lengths) + np.arange(lengths.sum())


#: Keys this close (frames) are at the same frame.
SAME_FRAME = 1e-4


def spliced_channels(ours, original, lo, hi, splice_lo, splice_hi):
    """Our keys between lo and hi, the original keys outside, per channel.

    The boundary keys keep their stored value (set by the caller), their outer handle (made FREE so
    that Blender keeps it) and, at hi, the original's interpolation and easing after it.
    """
    if not (splice_lo or splice_hi):
        return ours
    free = animio.HANDLE_TYPE_VALUES["FREE"]
    combined = []
    for mine, theirs in zip(ours, original.channels):
        if theirs is None or theirs.key_count == 0:
            combined.append(mine)
            continue
        frames = theirs.frames
        before = frames < lo - SAME_FRAME
        after = frames > hi + SAME_FRAME
        parts = {name: [getattr(theirs, name)[before], getattr(mine, name), getattr(theirs, name)[after]]
                 for name in ("co", "handle_left", "handle_right", "interpolation",
                              "handle_left_type", "handle_right_type")}
        easing = [theirs.easing[before], np.zeros(mine.key_count, dtype=np.int32), theirs.easing[after]]
        if splice_lo:
            at = int(np.flatnonzero(np.abs(frames - lo) < SAME_FRAME)[0])
            parts["handle_left"][1] = parts["handle_left"][1].copy()
            parts["handle_left"][1][0] = theirs.handle_left[at]
            parts["handle_left_type"][1] = parts["handle_left_type"][1].copy()
            parts["handle_left_type"][1][0] = free
        if splice_hi:
            at = int(np.flatnonzero(np.abs(frames - hi) < SAME_FRAME)[0])
            for name, value in (("handle_right", theirs.handle_right[at]), ("handle_right_type", free),
                                ("interpolation", theirs.interpolation[at])):
                parts[name][1] = parts[name][1].copy()
                parts[name][1][-1] = value
            easing[1][-1] = theirs.easing[at]
        joined = {name: np.concatenate(arrays) for name, arrays in parts.items()}
        combined.append(animio.CurveKeys(joined["co"], joined["handle_left"], joined["handle_right"],
                                         joined["interpolation"].astype(np.int32),
                                         handle_left_type=joined["handle_left_type"].astype(np.int32),
                                         handle_right_type=joined["handle_right_type"].astype(np.int32),
                                         easing=np.concatenate(easing).astype(np.int32),
                                         easing_parameters=_spliced_easing_parameters(theirs, mine.key_count,
                                                                                      before, after, hi)))
    return combined


def _spliced_easing_parameters(theirs, count: int, before, after, hi):
    """The original's back/amplitude/period on its keys kept outside the range (and at hi, whose segment
    after it stays the original's); Blender's defaults on ours, which are BEZIER and never read them."""
    if theirs.easing_parameters is None:
        return None
    ours = np.tile(np.float32(_BLENDER_EASING_DEFAULTS), (count, 1))
    at_hi = np.flatnonzero(np.abs(theirs.frames - hi) < SAME_FRAME)
    if len(at_hi) and count:
        ours[-1] = theirs.easing_parameters[at_hi[0]]
    return np.concatenate([theirs.easing_parameters[before], ours, theirs.easing_parameters[after]])


# back, amplitude, period of a key inserted in the UI (BKE's defaults).
_BLENDER_EASING_DEFAULTS = (1.70158, 0.8, 4.1)
