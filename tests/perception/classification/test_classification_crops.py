import numpy as np

from perception.classification.crops import crop_window, pseudo_ir, square_crop


def test_crop_is_centred_padded_and_square():
    img = np.zeros((200, 300, 3), np.uint8)
    img[90:110, 140:160] = 255  # 20 px target centred at (150, 100)
    crop = square_crop(img, (140, 90, 160, 110), size=60, padding=2.0, min_size=8)
    assert crop.shape == (60, 60, 3)
    # window 40 px -> target covers the middle half of the crop
    bright = np.argwhere(crop[..., 0] > 127)
    assert bright[:, 0].min() == 15 and bright[:, 0].max() == 44
    assert bright[:, 1].min() == 15 and bright[:, 1].max() == 44


def test_min_size_and_border_replicate():
    assert crop_window((10, 10, 14, 12), 1.5, 32.0) == (12.0, 11.0, 32.0)
    img = np.zeros((50, 50), np.uint8)
    img[:, :5] = 200
    crop = square_crop(img, (0, 20, 4, 24), size=32, padding=1.5, min_size=32)
    assert crop.shape == (32, 32)
    assert crop[:, 0].min() == 200  # left of the image is the replicated border column


def test_pseudo_ir_inverts_dark_target():
    rng = np.random.default_rng(0)
    img = (150 + rng.integers(0, 40, (64, 64, 3))).astype(np.uint8)  # bright textured sky
    img[28:36, 28:36] = 10  # dark drone
    p = pseudo_ir(img)
    assert p.shape == (64, 64, 3) and (p[..., 0] == p[..., 2]).all()
    assert p[32, 32, 0] > 200 and np.median(p[..., 0]) < 160
