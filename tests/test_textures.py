import itertools

import numpy as np
import pytest

from etsim.scene.textures import TEXTURE_KINDS, make_texture

SIZE = 256


def _gray(kind: str, seed: int, **kwargs) -> np.ndarray:
    return make_texture(kind, np.random.default_rng(seed), SIZE, **kwargs).astype(float).mean(axis=2) / 255.0


@pytest.fixture(scope="module")
def textures() -> dict[str, np.ndarray]:
    return {kind: _gray(kind, 7) for kind in TEXTURE_KINDS}


def test_shape_and_dtype():
    image = make_texture("mix", np.random.default_rng(0), 64)
    assert image.shape == (64, 64, 3)
    assert image.dtype == np.uint8


def _seam_is_like_interior(gray: np.ndarray, axis: int) -> bool:
    """The wrap-around step (last -> first column/row) is no larger than typical interior steps."""
    interior = np.abs(np.diff(gray, axis=axis)).mean(axis=1 - axis)  # (SIZE - 1,) mean |step| per seam
    seam = np.abs(np.take(gray, 0, axis=axis) - np.take(gray, -1, axis=axis)).mean()
    median = np.median(interior)
    spread = np.quantile(interior, 0.995) - median  # the top of the interior distribution
    return bool(seam <= median + 2.0 * spread)


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
@pytest.mark.parametrize("axis", [0, 1])
def test_tiles_seamlessly(textures, kind, axis):
    assert _seam_is_like_interior(textures[kind], axis)


def test_seam_check_rejects_non_periodic_images():
    # Sanity check of the statistic: a ramp and a non-periodic crop of a texture both have a visible seam.
    ramp = np.tile(np.linspace(0.0, 1.0, SIZE), (SIZE, 1))
    assert not _seam_is_like_interior(ramp, 1)
    crop = _gray("blobs", 0)[:, : SIZE // 2 + 17]
    assert not _seam_is_like_interior(crop, 1)


def _radial_power_slope(gray: np.ndarray) -> float:
    size = gray.shape[0]
    power = np.abs(np.fft.fft2(gray - gray.mean())) ** 2
    freqs = np.fft.fftfreq(size)
    radius = np.hypot(freqs[:, None], freqs[None, :])
    edges = np.geomspace(4.0 / size, 0.25, 16)
    centres, means = [], []
    for lo, hi in itertools.pairwise(edges):
        ring = (radius >= lo) & (radius < hi)
        centres.append(np.sqrt(lo * hi))
        means.append(power[ring].mean())
    slope, _ = np.polyfit(np.log(centres), np.log(means), 1)
    return float(slope)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pink_power_spectrum_slope(seed):
    gray = make_texture("pink", np.random.default_rng(seed), 512).astype(float).mean(axis=2)
    assert _radial_power_slope(gray) == pytest.approx(-2.0, abs=0.4)


def test_white_noise_slope_is_flat():
    # Independent check of the slope estimator: white noise has a flat spectrum.
    assert _radial_power_slope(np.random.default_rng(0).random((512, 512))) == pytest.approx(0.0, abs=0.2)


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_deterministic(kind):
    a = make_texture(kind, np.random.default_rng(3), 64)
    b = make_texture(kind, np.random.default_rng(3), 64)
    c = make_texture(kind, np.random.default_rng(4), 64)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
def test_local_contrast_everywhere(textures, kind):
    gray = textures[kind]
    blocks = gray.reshape(SIZE // 32, 32, SIZE // 32, 32).std(axis=(1, 3))
    assert blocks.min() > 0.02, f"{kind}: flattest 32x32 block has std {blocks.min():.4f}"
    assert 0.15 < gray.std() < 0.25  # contrast 0.8 -> std 0.2


@pytest.mark.parametrize("kind", TEXTURE_KINDS)
@pytest.mark.parametrize("mean", [0.3, 0.5, 0.7])
def test_mean_brightness(kind, mean):
    gray = _gray(kind, 1, mean=mean, contrast=0.6)
    assert gray.mean() == pytest.approx(mean, abs=0.02)


def test_contrast_controls_std():
    low, high = _gray("pink", 0, contrast=0.2), _gray("pink", 0, contrast=0.8)
    assert low.std() == pytest.approx(0.05, rel=0.1)
    assert high.std() / low.std() == pytest.approx(4.0, rel=0.1)


def test_tint_scales_channels():
    image = make_texture("blobs", np.random.default_rng(0), 64, tint=(1.0, 0.5, 0.25), mean=0.4, contrast=0.4)
    means = image.reshape(-1, 3).mean(axis=0)
    np.testing.assert_allclose(means / means[0], [1.0, 0.5, 0.25], atol=0.01)


@pytest.mark.parametrize("kind", ["checker", "stripes", "speckle", "blobs"])
def test_scale_changes_feature_size(kind):
    # Larger scale -> larger features -> smaller mean gradient relative to the std.
    fine, coarse = _gray(kind, 0, scale=0.5), _gray(kind, 0, scale=2.0)

    def roughness(g):
        return np.abs(np.diff(g, axis=1)).mean() / g.std()

    assert roughness(coarse) < 0.8 * roughness(fine)


def test_unknown_kind():
    with pytest.raises(ValueError, match=r"'marble'.*pink.*mix"):
        make_texture("marble", np.random.default_rng(0))
