"""How much work numpy is given at once: the cache block sizes, in one place.

numpy is several times faster on blocks of some thousands of samples, whose temporaries stay in the
processor's cache and in memory the allocator keeps, than on a wide batch at once; much smaller
blocks pay numpy's cost per call too often. The sizes were tuned with benchmarks/ on the
development machine; change them here, and measure with the benchmarks before and after.
"""

#: Samples (one float64 or float32 per array) per block, for work with a few temporaries per sample:
#: the sign chains of continuity, the paths of splines, the (key pair, frame) table of curve_eval.
CACHE_BLOCK_SAMPLES = 16384

#: Rows per block, for work with many temporaries per row: (n, 3) Euler steps, the (6, n) sines of a
#: gimbal analysis, the fifteen working rows of an Euler conversion, the angles between quaternions.
CACHE_BLOCK_ROWS = 8192

#: Rows per block when rotation values of shape (n, 4) are normalized in place (animio.evaluation).
NORMALIZE_BLOCK_ROWS = 4096
