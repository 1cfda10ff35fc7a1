"""Procedural, seamlessly tiling textures with natural-image statistics.

Event cameras and corner detectors need structure everywhere, at several scales, so every texture here
has local contrast in every region and tiles periodically (the left edge continues the right edge, the
top continues the bottom): convolutions are done with FFTs on the periodic grid and gratings use
integer wave vectors. All randomness comes from the caller's ``numpy.random.Generator``; the same
generator state gives the same bytes.

Fields are built as zero-mean float arrays and mapped to brightness at the end:
``gray = clip(mean + 0.25 * contrast * field / std(field), 0, 1)``, so ``contrast`` = 4 x the standard
deviation of the brightness (0.8 -> std 0.2) and ``mean`` its mean (up to clipping).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

TEXTURE_KINDS = ("pink", "speckle", "checker", "blobs", "stripes", "mix")

_BASE_CELLS = 8  # default feature period = size / 8 px at scale 1 (checker, stripes, blob spacing)
_GRAIN = 0.12  # std of the fine pink grain added to structured kinds, relative to their own std


def _wrapped_coords(size: int) -> np.ndarray:
    """Signed periodic pixel offsets from pixel 0: 0, 1, ..., size/2 - 1, -size/2, ..., -1."""
    return (np.arange(size) + size // 2) % size - size // 2


def _standardize(field: np.ndarray) -> np.ndarray:
    """Return the field with zero mean and unit std (a constant field becomes zeros)."""
    field = field - field.mean()
    std = field.std()
    return field / std if std > 0 else field


def _periodic_convolve(image: np.ndarray, kernel: np.ndarray) -> np.ndarray:
    """Circular 2D convolution via FFT; the kernel is centred at pixel (0, 0) on the periodic grid."""
    return np.fft.irfft2(np.fft.rfft2(image) * np.fft.rfft2(kernel), s=image.shape)


def _impulses(rng: np.random.Generator, size: int, count: int) -> np.ndarray:
    """Scatter ``count`` impulses with random signed amplitudes in [-1, 1] on a size x size grid."""
    image = np.zeros((size, size))
    rows, cols = rng.integers(0, size, (2, count))
    np.add.at(image, (rows, cols), rng.uniform(-1.0, 1.0, count))
    return image


def _pink_field(
    rng: np.random.Generator, size: int, scale: float = 1.0, beta: float = 1.0, longest_period: float = np.inf
) -> np.ndarray:
    """Noise with a 1/f^beta amplitude spectrum (power 1/f^(2 beta)), periodic by construction.

    ``scale`` > 1 low-passes above ``0.5 / scale`` cycles/px (finest features ``scale`` x larger);
    periods longer than ``longest_period`` px are removed.
    """
    freqs = np.fft.fftfreq(size)
    radius = np.hypot(freqs[:, None], freqs[None, :])
    radius[0, 0] = np.inf  # drop the DC term
    amplitude = radius**-beta / np.sqrt(1.0 + (radius * 2.0 * scale) ** 16)
    amplitude[radius < 1.0 / longest_period] = 0.0
    white = np.fft.fft2(rng.standard_normal((size, size)))
    return _standardize(np.fft.ifft2(white * amplitude).real)


def _grain(rng: np.random.Generator, size: int, scale: float) -> np.ndarray:
    """Fine pink grain with periods below 32 x ``scale`` px, so no region of a texture is flat."""
    return _pink_field(rng, size, scale, longest_period=min(size, 32.0 * scale))


def _octave_weights(octaves: int) -> list[tuple[int, float]]:
    """Octave index k (feature size / 2^k) and its amplitude weight 2^-k (a 1/f spectrum across octaves)."""
    return [(k, 0.5**k) for k in range(max(1, octaves))]


def _pink(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """Scale-free 1/f noise: already spans every octave, so ``octaves`` has no effect."""
    del octaves
    return _pink_field(rng, size, scale)


def _speckle(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """Bright and dark soft-edged dots of several radii on a pink-noise background."""
    dx = _wrapped_coords(size)
    dist = np.hypot(dx[:, None], dx[None, :])
    field = np.zeros((size, size))
    for k, weight in _octave_weights(octaves):
        radius = max(1.0, size / (4 * _BASE_CELLS) * scale / 2**k)
        disk = 1.0 / (1.0 + np.exp((dist - radius) / max(0.5, 0.15 * radius)))
        count = max(4, int(0.35 * size**2 / (np.pi * radius**2)))
        field += weight * np.tanh(2.0 * _periodic_convolve(_impulses(rng, size, count), disk))
    return _standardize(field) + 0.35 * _pink_field(rng, size, scale)


def _checker(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """Checkerboards with an integer number of periods per tile and jittered per-cell brightness."""
    field = np.zeros((size, size))
    periods = max(1, round(_BASE_CELLS / scale))
    for k, weight in _octave_weights(octaves):
        cells = min(size, 2 * periods * 2**k)
        index = np.arange(size) * cells // size
        parity = (index[:, None] + index[None, :]) % 2 * 2.0 - 1.0
        jitter = rng.uniform(0.4, 1.0, (cells, cells))[index[:, None], index[None, :]]
        field += weight * parity * jitter
    return _standardize(field) + _GRAIN * _grain(rng, size, scale)


def _blobs(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """Overlapping elliptical Gaussians of random orientation, several per octave, wrapped periodically."""
    dx = _wrapped_coords(size).astype(float)
    field = np.zeros((size, size))
    for k, weight in _octave_weights(octaves):
        sigma = max(1.0, size / (2 * _BASE_CELLS) * scale / 2**k)
        count = max(2, int(0.5 * size**2 / (np.pi * sigma**2)) // 4)
        for _ in range(4):  # four random ellipse shapes per octave
            theta, aspect = rng.uniform(0.0, np.pi), rng.uniform(1.0, 3.0)
            u = np.cos(theta) * dx[None, :] + np.sin(theta) * dx[:, None]
            v = -np.sin(theta) * dx[None, :] + np.cos(theta) * dx[:, None]
            kernel = np.exp(
                -0.5 * ((u / (sigma * np.sqrt(aspect))) ** 2 + (v * np.sqrt(aspect) / sigma) ** 2)
            )
            field += weight * _periodic_convolve(_impulses(rng, size, count), kernel)
    return np.tanh(0.8 * _standardize(field)) + _GRAIN * _grain(rng, size, scale)  # tanh: no saturated peaks


def _stripes(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """Sums of sine and soft square gratings with integer wave vectors (seamless) at random orientations."""
    phase_x = 2.0 * np.pi * np.arange(size) / size
    field = np.zeros((size, size))
    for k, weight in _octave_weights(octaves):
        cycles = _BASE_CELLS * 2**k / scale
        for _ in range(3):
            theta = rng.uniform(0.0, np.pi)
            kx, ky = round(cycles * np.cos(theta)), round(cycles * np.sin(theta))
            if kx == 0 and ky == 0:
                kx = 1
            wave = np.sin(kx * phase_x[None, :] + ky * phase_x[:, None] + rng.uniform(0.0, 2.0 * np.pi))
            sharpness = rng.uniform(0.5, 4.0)  # ~sine at 0.5, ~square at 4
            field += weight * np.tanh(sharpness * wave) / np.tanh(sharpness)
    return _standardize(field) + _GRAIN * _grain(rng, size, scale)


def _mix(rng: np.random.Generator, size: int, scale: float, octaves: int) -> np.ndarray:
    """A random convex blend of two or three of the other kinds."""
    names = [name for name in _KIND_FIELDS if name != "mix"]
    chosen = rng.choice(len(names), size=int(rng.integers(2, 4)), replace=False)
    weights = rng.dirichlet(np.ones(len(chosen)))
    parts = [_KIND_FIELDS[names[i]](rng, size, scale, octaves) for i in chosen]
    return _standardize(sum(w * _standardize(p) for w, p in zip(weights, parts, strict=True)))


_KIND_FIELDS: dict[str, Callable[[np.random.Generator, int, float, int], np.ndarray]] = {
    "pink": _pink,
    "speckle": _speckle,
    "checker": _checker,
    "blobs": _blobs,
    "stripes": _stripes,
    "mix": _mix,
}


def make_texture(
    kind: str,
    rng: np.random.Generator,
    size: int = 512,
    *,
    scale: float = 1.0,
    contrast: float = 0.8,
    mean: float = 0.5,
    tint: tuple[float, float, float] = (1.0, 1.0, 1.0),
    octaves: int = 3,
) -> np.ndarray:
    """Make a seamlessly tiling RGB texture of one of ``TEXTURE_KINDS``.

    Args:
        kind: One of ``TEXTURE_KINDS``.
        rng: Source of all randomness; the same state gives the same bytes.
        size: Side of the square tile in pixels.
        scale: Multiplies the feature size (1.0: base period size / 8 px).
        contrast: Four times the brightness standard deviation (before clipping to [0, 1]).
        mean: Mean brightness in [0, 1].
        tint: Per-channel multipliers (R, G, B) applied to the gray texture.
        octaves: Number of feature scales, each a factor 2 finer than the previous ("pink" is scale-free).

    Returns:
        (size, size, 3) uint8 image, periodic in both axes.

    Raises:
        ValueError: If ``kind`` is unknown or ``size``/``scale`` are not positive.
    """
    if kind not in _KIND_FIELDS:
        raise ValueError(f"unknown texture kind {kind!r}; valid kinds: {', '.join(TEXTURE_KINDS)}")
    if size < 8 or scale <= 0:
        raise ValueError(f"texture size must be >= 8 and scale > 0, got size={size}, scale={scale}")
    field = _standardize(_KIND_FIELDS[kind](rng, size, scale, octaves))
    gray = np.clip(mean + 0.25 * contrast * field, 0.0, 1.0)
    rgb = np.clip(gray[:, :, None] * np.asarray(tint, dtype=float), 0.0, 1.0)
    return np.round(rgb * 255.0).astype(np.uint8)
