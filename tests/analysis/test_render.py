import matplotlib.image as mpimg
import numpy as np

from cafe_ad.analysis.config import RenderConfig
from cafe_ad.analysis.render import KeptIndices, box_corners, render_bev
from tests.analysis.builders import make_sample


def test_png_has_the_configured_size_and_is_not_blank(tmp_path):
    s = make_sample("00000000000000aa", "stationary", 1, seed=3, agents=8)
    cfg = RenderConfig(size_px=(320, 240), dpi=80, view_m=40.0)
    plan = np.stack([np.linspace(0, 30, 80), np.zeros(80)], axis=1)
    kept = KeptIndices(agent=np.array([0, 2, 4]), map=np.arange(5), static=np.array([0]))
    path = render_bev(s, tmp_path / "bev.png", cfg, current_index=20, plan=plan, kept=kept, title="test")
    img = mpimg.imread(path)
    assert img.shape[:2] == (240, 320)
    assert img[..., :3].std() > 0.01  # something was drawn
    plain = render_bev(s, tmp_path / "plain.png", cfg, current_index=20)
    assert plain.stat().st_size > 0 and plain.read_bytes() != path.read_bytes()


def test_box_corners_of_a_rotated_box():
    c = box_corners(np.array([[1.0, 2.0]]), np.array([np.pi / 2]), np.array([4.0]), np.array([2.0]))
    assert np.allclose(c[0, 0], [0.0, 4.0])  # front-left corner of a box heading +y
