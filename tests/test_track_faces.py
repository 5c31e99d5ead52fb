"""Targets on both faces of each wheel (rig ``face: inner``): the small wheel's outer and the big wheel's inner
face point the same way, so one camera sees two points on the axle L0 apart; on exact and noisy synthetic
detections the tracker's heading then comes from the two centres, not from one square's tilt."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_track import _face_corners as _square  # one square-on-a-face construction for both files

from pdm.io.rig import load_rig
from pdm.vision.camera import look_at, project
from pdm.vision.detect import Detections
from pdm.vision.rig import intrinsics_from_fov
from pdm.vision.track import track

ROOT = Path(__file__).resolve().parents[1]
FOUR = """targets:
  - {id: 10, wheel: small, size: 36 mm, height: 29.98 mm, offset: 13.99 mm}
  - {id: 11, wheel: big, size: 46 mm, height: 38.46 mm, offset: 13.99 mm}
  - {id: 12, wheel: small, face: inner, size: 36 mm, height: 30.97 mm, offset: 13.99 mm}
  - {id: 13, wheel: big, face: inner, size: 46 mm, height: 37.48 mm, offset: 13.99 mm}
"""


def _rig4(tmp_path):
    """The shipped rig with a target on each wheel's outer and inner face instead of its rider cards."""
    text = (ROOT / "rigs" / "basic.yaml").read_text()
    start, end = text.index("targets:"), text.index("camera:")
    f = tmp_path / "rig4.yaml"
    f.write_text(text[:start] + FOUR + text[end:])
    return load_rig(f)


def _clip(rig, cam, R, t, ids, n=50, noise_px=0.0, seed=0):
    """Detections of the targets ``ids`` while the object rolls on a circle (heading 0 -> 40 deg after 10 frames)."""
    rng = np.random.default_rng(seed)
    alpha = rig.axle_line()[1]  # the tilt of the rig's four heights (0.01 mm figures: not quite on one line)
    dets, truth = [], []
    for k in range(n):
        tt = (k - 10) / 30.0
        th = 0.0 if tt <= 0 else np.radians(40.0) * min(1.0, (tt / 1.3) ** 2)
        e = np.array([np.cos(th), np.sin(th)])
        e3 = np.array([np.cos(alpha) * e[0], np.cos(alpha) * e[1], np.sin(alpha)])
        sc = np.array([-0.852 + 0.852 * np.cos(th), 0.852 * np.sin(th)])
        centres = {"small": sc, "big": sc + rig.axle_length * e}
        got_ids, corners = [m.id for m in rig.markers], [project(m.corners(), cam, R, t) for m in rig.markers]
        for tgt in rig.targets:
            if tgt.id not in ids:
                continue
            c = np.array([*(centres[tgt.wheel] + tgt.normal_sign * tgt.offset * e), tgt.height])
            got_ids.append(tgt.id)
            corners.append(project(_square(c, tgt.normal_sign * e3, tgt.size, -th * 28.4), cam, R, t))
        c = np.array(corners) + rng.normal(0, noise_px, (len(got_ids), 4, 2))
        dets.append(Detections(tt, np.array(got_ids), c))
        truth.append((*sc, th))
    return dets, np.array(truth)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    rig = _rig4(tmp_path_factory.mktemp("rig"))
    cam = intrinsics_from_fov(1280, 720, np.radians(40))
    R, t = look_at((-0.8, -0.55, 0.85), (0.0, 0.3, 0.0))
    return rig, cam, R, t


@pytest.mark.parametrize("ids", [(10, 13), (12, 11), (10, 11, 12, 13), (13,), (12,)])
def test_any_pair_of_faces_gives_the_exact_path(setup, ids):
    rig, cam, R, t = setup
    dets, truth = _clip(rig, cam, R, t, ids)
    tr = track(dets, rig, cam, "synthetic")
    np.testing.assert_allclose(tr.xy_surface, truth[tr.frame, :2], atol=1e-7)
    np.testing.assert_allclose(tr.heading_surface, truth[tr.frame, 2], atol=1e-7)
    wheels = {tg.wheel for tg in rig.targets if tg.id in ids}
    assert tr.both.all() == (len(wheels) == 2) and tr.from_big.all() == (wheels == {"big"})


def test_two_faces_facing_the_camera_beat_one_squares_tilt(setup):
    """0.3 px corner noise: the heading from the small wheel's outer and the big wheel's inner face (L0 apart) is
    several times better than from the small outer face's tilt alone."""
    rig, cam, R, t = setup
    errs = {}
    for ids in ((10,), (10, 13)):
        dets, truth = _clip(rig, cam, R, t, ids, noise_px=0.3, seed=1)
        tr = track(dets, rig, cam, "synthetic")
        dh = tr.heading_surface - truth[tr.frame, 2]
        errs[ids] = float(np.sqrt(np.mean(dh**2)))
    assert errs[(10, 13)] < 0.25 * errs[(10,)], errs


def test_rig_faces_rules(tmp_path):
    from pdm.core.errors import ConfigError

    rig = _rig4(tmp_path)
    assert [t.face for t in rig.targets] == ["outer", "outer", "inner", "inner"]
    assert [t.normal_sign for t in rig.targets] == [-1, 1, 1, -1]
    bad = tmp_path / "bad.yaml"
    bad.write_text((tmp_path / "rig4.yaml").read_text().replace("face: inner, size: 36", "face: outer, size: 36"))
    with pytest.raises(ConfigError, match="once each per face"):
        load_rig(bad)
    bad.write_text((tmp_path / "rig4.yaml").read_text().replace("face: inner, size: 36", "face: side, size: 36"))
    with pytest.raises(ConfigError, match="must be outer or inner"):
        load_rig(bad)


def test_rig_sheet_prints_every_face_target_at_true_scale(tmp_path, capsys):
    """pdm-sim rig sheet: the four-face rig's markers (two A4 pages: a PDF), each label naming its wheel and face;
    a smaller one on one page as PNG, whose squares' pixel size at 300 dpi is their size in the rig."""
    import cv2

    from pdm.cli import main
    from pdm.report.sheet import _layout
    from pdm.vision.detect import make_detector

    rig = _rig4(tmp_path)
    labels = [item[5] for page in _layout(rig) for item in page]
    assert "target 13: big wheel, inner face, centred on the axle" in labels
    assert "target 10: small wheel, outer face, centred on the axle" in labels
    pdf = tmp_path / "t.pdf"
    assert main(["rig", "sheet", str(tmp_path / "rig4.yaml"), "--out", str(pdf)]) == 0
    assert pdf.read_bytes().startswith(b"%PDF") and pdf.read_bytes().count(b"/Type /Page") >= 2
    png, small = tmp_path / "t.png", tmp_path / "small.yaml"
    text = (tmp_path / "rig4.yaml").read_text().replace("size: 60 mm", "size: 30 mm")
    small.write_text("\n".join(ln for ln in text.splitlines() if "id: 4," not in ln and "id: 5," not in ln))
    shipped = load_rig(small)  # four 30 mm platform markers and the four face targets: one page
    assert main(["rig", "sheet", str(small), "--out", str(png)]) == 0
    img = cv2.imread(str(png), cv2.IMREAD_GRAYSCALE)
    assert np.allclose(img.shape[:2], (297 / 25.4 * 300, 210 / 25.4 * 300), atol=1)  # A4 at 300 dpi
    corners, ids, _ = make_detector(shipped.dictionary).detectMarkers(img)
    found = {int(i): c.reshape(4, 2) for i, c in zip(ids.ravel(), corners)}
    for t in [*shipped.targets, *shipped.markers]:
        side = np.mean(np.linalg.norm(np.diff(np.vstack([found[t.id], found[t.id][:1]]), axis=0), axis=1))
        assert side == pytest.approx(t.size / 0.0254 * 300, rel=0.02), t
