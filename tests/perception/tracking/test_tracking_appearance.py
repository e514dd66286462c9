import numpy as np

from perception.tracking.appearance import box_contrast


def test_box_contrast_is_the_target_against_its_surroundings():
    sky = np.full((100, 100, 3), 200, np.uint8)
    dark, white = sky.copy(), sky.copy()
    dark[40:46, 40:48] = 30
    white[40:46, 40:48] = 250
    box = np.array([40.0, 40.0, 48.0, 46.0])
    d, w = box_contrast(dark, box), box_contrast(white, box)
    assert d.shape == (3,) and np.all(d < -0.5) and np.all(w > 0.1)
    # The same target with the whole view 60 levels darker keeps its contrast.
    grey = sky.copy()
    grey[40:46, 40:48] = 90
    dim = grey - np.uint8(60)
    np.testing.assert_allclose(box_contrast(dim, box), box_contrast(grey, box), atol=1e-6)
    np.testing.assert_allclose(box_contrast(grey, box), -110 / 255.0, atol=1e-6)
    # Grey (IR) frames give one channel; a box wholly outside the frame gives nothing.
    assert box_contrast(dark[:, :, 0], box).shape == (1,)
    assert box_contrast(dark, np.array([120.0, 40.0, 130.0, 46.0])) is None
    # A box at the border measures against the part of the ring inside the frame.
    edge = sky.copy()
    edge[40:46, 95:100] = 30
    assert np.all(box_contrast(edge, np.array([95.0, 40.0, 103.0, 46.0])) < -0.5)
