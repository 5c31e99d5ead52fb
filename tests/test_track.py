"""Tracking (pdm.vision, pdm.io.rig/video, pdm-sim track): geometry on exact synthetic detections, the rig
file's rules and every bad input of issue 18 through the CLI (one line, exit 2, nothing written)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pdm.cli import main
from pdm.io.rig import load_rig
from pdm.vision.camera import look_at, project, rays_to_plane
from pdm.vision.detect import Detections, square_center
from pdm.vision.rig import intrinsics_from_fov
from pdm.vision.track import track

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "rigs" / "basic.yaml"


def _face_corners(centre, normal, size, spin):
    """3-D corners of a square target on a face (normal along the axle), rotated by the wheel's spin."""
    n = normal / np.linalg.norm(normal)
    a = np.cross(n, [0.0, 0.0, 1.0])
    a /= np.linalg.norm(a)
    b = np.cross(n, a)
    u = np.cos(spin) * a + np.sin(spin) * b
    v = np.cross(n, u)
    h = size / 2
    return np.array([centre - h * u + h * v, centre + h * u + h * v, centre + h * u - h * v, centre - h * u - h * v])


def _card_corners(centre, axle, size, roll, lift=0.0):
    """3-D corners of a rider card over the axle point ``centre``: its normal the level one (perpendicular to the
    axle direction ``axle``, nearest +z) turned by ``roll`` about the axle, the card ``lift`` along that normal,
    its right edge along the axle (towards the big wheel)."""
    e = axle / np.linalg.norm(axle)
    n = np.array([0.0, 0.0, 1.0]) - e[2] * e
    n /= np.linalg.norm(n)
    n = np.cos(roll) * n + np.sin(roll) * np.cross(e, n)  # Rodrigues about e (n is perpendicular to it)
    v = np.cross(n, e)
    c, h = centre + lift * n, size / 2
    return np.array([c - h * e + h * v, c + h * e + h * v, c + h * e - h * v, c - h * e - h * v])


def _corners(tgt, centre, e3, spin, roll):
    """A target's 3-D corners: a face square (spinning with the wheel) or a rider card (rolled, not spinning)."""
    if tgt.rider:
        return _card_corners(centre, e3, tgt.size, roll, tgt.lift)
    return _face_corners(centre, tgt.normal_sign * e3, tgt.size, spin)


def _tilt(rig):
    """The axle's tilt implied by the rig's target heights (the axle's heights under two targets' centres)."""
    s, b = rig.targets[0], rig.targets[1]
    return np.arctan2(b.height - s.height, rig.axle_position(b) - rig.axle_position(s))


def _synthetic_clip(rig, cam, R, t, n=60, noise_px=0.0, seed=0, hide_big=False):
    """Detections of all the rig's targets while the object rolls on a circle (heading 0 -> 60 deg) after 10
    frames at rest; the rider cards swing about the axle by up to 3 deg. ``hide_big``: no big-wheel target."""
    rng = np.random.default_rng(seed)
    alpha = _tilt(rig)
    R0 = 0.852
    dets, truth = [], []
    for k in range(n):
        tt = k / 30.0 - 10 / 30.0
        th = 0.0 if tt <= 0 else np.radians(60.0) * min(1.0, (tt / 1.6) ** 2)
        e = np.array([np.cos(th), np.sin(th)])
        e3 = np.array([np.cos(alpha) * np.cos(th), np.cos(alpha) * np.sin(th), np.sin(alpha)])  # the tilted axle
        sc = np.array([-R0 + R0 * np.cos(th), R0 * np.sin(th)])  # small centre on the surface
        ids = [m.id for m in rig.markers]
        corners = [project(m.corners(), cam, R, t) for m in rig.markers]
        spin, roll = -th * R0 / 0.03, np.radians(3.0) * np.sin(0.4 * k)
        for tgt in rig.targets:
            if hide_big and tgt.wheel == "big":
                continue
            centre = np.array([*(sc + rig.axle_position(tgt) * e), tgt.height])
            ids.append(tgt.id)
            corners.append(project(_corners(tgt, centre, e3, spin, roll), cam, R, t))
        c = np.array(corners) + rng.normal(0, noise_px, (len(ids), 4, 2))
        dets.append(Detections(tt, np.array(ids), c))
        truth.append((tt, *sc, th))
    return dets, np.array(truth)


@pytest.fixture(scope="module")
def setup():
    rig = load_rig(RIG)
    cam = intrinsics_from_fov(1280, 720, np.radians(40))
    R, t = look_at((-0.8, -0.55, 0.85), (0.0, 0.3, 0.0))
    return rig, cam, R, t


def test_rays_to_plane_inverts_projection(setup):
    _rig, cam, R, t = setup
    pts = np.array([[0.1, 0.2, 0.03], [-0.3, 0.5, 0.0], [0.2, -0.1, 0.04]])
    uv = project(pts, cam, R, t)
    back = rays_to_plane(uv, cam, R, t, pts[:, 2])
    np.testing.assert_allclose(back, pts, atol=1e-9)


def test_square_center_is_the_projected_centre(setup):
    _rig, cam, R, t = setup
    c = np.array([0.05, 0.3, 0.03])
    corners = _face_corners(c, np.array([-1.0, -0.3, 0.0]), 0.04, 0.7)
    got = square_center(project(corners, cam, R, t))
    np.testing.assert_allclose(got, project(c[None], cam, R, t)[0], atol=1e-6)
    assert np.abs(project(corners, cam, R, t).mean(0) - got).max() > 1e-3  # the corners' mean is not the centre


def test_track_recovers_the_path_from_exact_detections(setup):
    rig, cam, R, t = setup
    dets, truth = _synthetic_clip(rig, cam, R, t)
    tr = track(dets, rig, cam, "synthetic")
    assert not tr.camera.moving and np.nanmax(tr.camera.rms) < 1e-6
    i = tr.frame
    np.testing.assert_allclose(tr.xy_surface, truth[i, 1:3], atol=1e-7)
    np.testing.assert_allclose(tr.heading, truth[i, 3], atol=1e-7)
    np.testing.assert_allclose(tr.xy, truth[i, 1:3], atol=1e-7)  # the synthetic start is the rig's origin
    assert abs(tr.t_release) < 1 / 30 + 1e-9 and tr.gaps == 0 and tr.both.all()


def test_track_with_one_target_and_noise(setup):
    rig, cam, R, t = setup
    dets, truth = _synthetic_clip(rig, cam, R, t, noise_px=0.1, hide_big=True)
    tr = track(dets, rig, cam, "synthetic")
    err = np.linalg.norm(tr.xy_surface - truth[tr.frame, 1:3], axis=1)
    assert np.sqrt(np.mean(err**2)) < 1e-3  # 0.1 px corner noise: well under a millimetre
    assert not tr.both.any()
    assert np.all(tr.sigma_xy > 0) and np.all(np.isfinite(tr.sigma_heading))


def test_moving_camera_is_refused_or_tracked_per_frame(setup):
    rig, cam, R, t = setup
    dets, _ = _synthetic_clip(rig, cam, R, t)
    R2, t2 = look_at((-0.75, -0.55, 0.85), (0.0, 0.3, 0.0))
    moved, _ = _synthetic_clip(rig, cam, R2, t2)
    clip = dets[:30] + moved[30:]
    from pdm.core.errors import ConfigError

    with pytest.raises(ConfigError, match="camera moves"):
        track(clip, rig, cam, "moving.mp4")
    tr = track(clip, rig, cam, "moving.mp4", per_frame=True)
    assert tr.camera.moving and len(tr.t) > 20


@pytest.mark.parametrize(
    "old,new,needle",
    [
        ("{id: 1, size", "{id: 0, size", "duplicate ArUco ID"),
        ("center: [400 mm, 300 mm]", "center: [410 mm, -140 mm]", "overlaps"),
        ("{id: 0, size: 60 mm", "{id: 0, size: 60", "unit"),
        ("DICT_4X4_50", "DICT_NOPE", "dictionary"),
        ("mount: rider, size: 48 mm, height: 28.68", "mount: hanger, size: 48 mm, height: 28.68", "face or rider"),
        (
            "mount: rider, size: 48 mm, height: 28.68 mm, offset: 51 mm}",
            "mount: face, size: 48 mm, height: 28.68 mm, offset: 51 mm, lift: 5 mm}",
            "rider card only",
        ),
        ("lift: 5 mm}", "lift: 5}", "unit"),
        ("offset: 51 mm}", "offset: 51 mm, lift: 2 mm}", "must be 0 for an outer rider"),
        ("lift: 5 mm}", "lift: 0 mm}", "inner rider rests on its bearing"),
        (
            "face: inner, mount: rider, size: 48 mm, height: 32.34",
            "face: outer, mount: rider, size: 48 mm, height: 32.34",
            "once each per face",
        ),
    ],
)
def test_bad_rig_files(tmp_path, capsys, old, new, needle):
    bad = tmp_path / "rig.yaml"
    bad.write_text(RIG.read_text().replace(old, new, 1))
    out = tmp_path / "run.csv"
    video = tmp_path / "v.mp4"
    video.write_bytes(b"\0" * 10)
    assert main(["track", str(video), "--rig", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "rig.yaml" in err
    assert not out.exists()


def test_rig_sizes_are_parsed_with_units():
    rig = load_rig(RIG)
    assert rig.markers[0].size == pytest.approx(0.06) and rig.target("small", "outer", "rider").height == pytest.approx(
        0.02868
    )
    assert len(rig.markers) >= 4 and rig.camera.width == 1280


@pytest.mark.parametrize("kind", ["empty", "garbage", "missing", "photos_without_times"])
def test_bad_videos(tmp_path, capsys, kind):
    video = tmp_path / "v.mp4"
    if kind == "empty":
        video.write_bytes(b"")
    elif kind == "garbage":
        video.write_bytes(b"this is not a video" * 50)
    elif kind == "photos_without_times":
        import cv2

        video = tmp_path / "photos"
        video.mkdir()
        cv2.imwrite(str(video / "a.png"), np.zeros((720, 1280), np.uint8))
    out = tmp_path / "run.csv"
    assert main(["track", str(video), "--rig", str(RIG), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "error" in err and video.name in err
    assert not out.exists()


def _clip(tmp_path, frames, size=(1280, 720)):
    from pdm.io.video import write_video

    path = tmp_path / "c.mp4"
    write_video(path, (np.full((size[1], size[0], 3), v, np.uint8) for v in frames), 30)
    return path


def test_video_round_trip_and_time_stamps(tmp_path):
    from pdm.io.video import probe, read_frames

    path = _clip(tmp_path, [0, 60, 120, 180, 240], (64, 48))
    info = probe(path)
    assert (info.width, info.height) == (64, 48)
    got = list(read_frames(path))
    assert len(got) == 5
    np.testing.assert_allclose([t for t, _ in got], np.arange(5) / 30, atol=1e-6)
    assert abs(float(got[2][1].mean()) - 120) < 3


def test_resolution_mismatch_and_no_markers(tmp_path, capsys):
    out = tmp_path / "run.csv"
    small = _clip(tmp_path, [128] * 3, (64, 48))
    assert main(["track", str(small), "--rig", str(RIG), "--out", str(out)]) == 2
    assert "another resolution" in capsys.readouterr().err
    blank = _clip(tmp_path, [128] * 3)
    assert main(["track", str(blank), "--rig", str(RIG), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "no platform markers found" in err and "3 frames" in err and "0, 1, 2" in err
    assert not out.exists()


# --- synthetic clips drawn with OpenCV (no renderer): every refusal of issue 18 through the CLI ----------------


def _draw(canvas, img, corners_uv):
    """Warp a marker image (with its white border) onto ``canvas`` at the projected outer corners (4, 2)."""
    import cv2

    h, w = img.shape
    src = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
    H = cv2.getPerspectiveTransform(src, np.float32(corners_uv))
    warped = cv2.warpPerspective(img, H, canvas.shape[::-1], flags=cv2.INTER_AREA, borderValue=0)
    mask = cv2.warpPerspective(np.full_like(img, 255), H, canvas.shape[::-1], flags=cv2.INTER_NEAREST)
    canvas[mask > 0] = warped[mask > 0]


def _write_synthetic(tmp_path, n_frames=40, markers=6, targets=True, move_at=None, size=(1280, 720)):
    """(video path, rig path): markers drawn by homography from the shipped rig's camera pose; the object's
    rider cards slide down the slope after 10 frames. ``move_at``: the camera shifts by 5 cm from that frame on."""
    import cv2

    from pdm.io.video import write_video
    from pdm.vision.detect import marker_image

    rig = load_rig(RIG)
    cam = intrinsics_from_fov(size[0], size[1], np.radians(40))
    text = RIG.read_text().replace("width: 1280", f"width: {size[0]}").replace("height: 720", f"height: {size[1]}")
    rig_file = tmp_path / "rig.yaml"
    rig_file.write_text(text)
    cards = (rig.target("small", "outer", "rider"), rig.target("big", "outer", "rider"))
    frames = []
    for k in range(n_frames):
        pos = np.array(rig.pose.position) + ([0.05, 0, 0] if move_at is not None and k >= move_at else 0.0)
        R, t = look_at(pos, rig.pose.look_at)
        canvas = np.full((size[1], size[0]), 200, np.uint8)
        for m in rig.markers[:markers]:
            c = m.corners()
            outer = c.mean(0) + 1.5 * (c - c.mean(0))  # the printed sheet: 25 % white border each side
            _draw(canvas, marker_image(rig.dictionary, m.id, 120, 0.25), project(outer, cam, R, t))
        if targets:
            tt = max(0, k - 10) / 30.0
            y = 0.5 * 0.3 * tt**2
            a = _tilt(rig)
            for card, x in zip(cards, (-cards[0].offset, rig.axle_length + cards[1].offset)):
                sq = _corners(card, np.array([x, y, card.height]), np.array([np.cos(a), 0.0, np.sin(a)]), 0.0, 0.0)
                sq = sq.mean(0) + (1 + 2 * card.margin) * (sq - sq.mean(0))  # the printed card: its white border
                _draw(canvas, marker_image(rig.dictionary, card.id, 120, card.margin), project(sq, cam, R, t))
        frames.append(cv2.cvtColor(canvas, cv2.COLOR_GRAY2RGB))
    video = tmp_path / "clip.mp4"
    write_video(video, frames, 30, crf=10)
    return video, rig_file


def test_synthetic_clip_is_tracked_through_the_cli(tmp_path, capsys):
    video, rig_file = _write_synthetic(tmp_path)
    out = tmp_path / "run.csv"
    assert main(["track", str(video), "--rig", str(rig_file), "--out", str(out), "--json"]) == 0
    import json

    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["gaps"] == 0 and summary["written"] >= 28
    from pdm.io.measurements import read_trajectory

    run = read_trajectory(out)
    assert abs(summary["t_release"] - 10 / 30) < 1 / 30
    # y of a uniform 0.3 m/s^2 slide from the true release (frame 10), at the clip's times of the written rows
    t_clip = run.t + summary["t_release"]
    truth = 0.5 * 0.3 * np.clip(t_clip - 10 / 30, 0, None) ** 2
    err = np.hypot(run.xy[:, 0], run.xy[:, 1] - truth)
    # two ~35 px cards after H.264: 0.64 mm rms, mostly the rest position (ten identical frames: one draw of the noise)
    assert np.sqrt(np.mean(err**2)) < 1e-3 and err.max() < 2.5e-3
    # a second run refuses nothing and writes the same file (pdm-sim's own output)
    before = out.read_bytes()
    assert main(["track", str(video), "--rig", str(rig_file), "--out", str(out)]) == 0
    assert out.read_bytes() == before


@pytest.mark.parametrize(
    "kw,needle",
    [
        ({"markers": 3, "n_frames": 12}, "fewer than four platform markers ever visible together"),
        ({"targets": False, "n_frames": 12}, "object targets never found"),
        ({"move_at": 12, "n_frames": 24}, "camera moves"),
        ({"n_frames": 16}, "shorter than the fit needs"),
    ],
)
def test_synthetic_refusals(tmp_path, capsys, kw, needle):
    video, rig_file = _write_synthetic(tmp_path, **kw)
    out = tmp_path / "run.csv"
    assert main(["track", str(video), "--rig", str(rig_file), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and needle in err and "clip.mp4" in err, err
    assert not out.exists()


# --- the rig reader on generated input (hypothesis): a Rig or a one-line ConfigError, nothing else -------------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_RIG_SCALARS = st.one_of(
    st.integers(-5, 2000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["60 mm", "60", "-1 mm", "1e9 m", "nan mm", "40 deg", "", "DICT_4X4_50", "small", "big"]),
    st.none(),
    st.booleans(),
)
_RIG_VALUES = st.recursive(_RIG_SCALARS, lambda v: st.lists(v, max_size=4) | st.dictionaries(st.sampled_from(
    ["id", "size", "center", "wheel", "height", "offset", "width", "height", "fovy", "fx", "x"]), v, max_size=4), max_leaves=10)  # fmt: skip


@settings(derandomize=True, max_examples=60, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])  # fmt: skip
@given(
    key=st.sampled_from(["dictionary", "axle_length", "platform", "targets", "camera", "render", "extra"]),
    value=_RIG_VALUES,
)
@pytest.mark.slow
def test_rig_reader_never_crashes(tmp_path, key, value):
    import yaml

    from pdm.core.errors import ConfigError

    doc = yaml.safe_load(RIG.read_text())
    doc[key] = value
    f = tmp_path / "rig.yaml"
    f.write_text(yaml.safe_dump(doc))
    try:
        load_rig(f)
    except ConfigError as e:
        assert "\n" not in str(e) and "rig.yaml" in str(e)


def test_examples_ship_the_rig_and_the_clip(tmp_path, capsys):
    assert main(["examples", str(tmp_path / "ex")]) == 0
    assert (tmp_path / "ex" / "rigs" / "basic.yaml").is_file()
    clip = tmp_path / "ex" / "videos" / "basic.mp4"
    assert clip.is_file() and clip.stat().st_size < 4 << 20  # a few MB at most (issue 18)
    assert load_rig(tmp_path / "ex" / "rigs" / "basic.yaml").marker_ids == load_rig(RIG).marker_ids


def test_calibrate_from_a_charuco_clip(tmp_path, capsys):
    """Views of a 7x5 ChArUco board (30/22 mm) drawn by homography from a known ideal camera: the calibration
    recovers its focal length and centre; too few views are refused with one line."""
    import cv2

    from pdm.io.rig import load_camera
    from pdm.io.video import write_video
    from pdm.vision.calibrate import Board, make_board

    board = Board((7, 5), 0.03, 0.022)
    ppm = 4000  # board image pixels per metre
    img = make_board(board).generateImage((int(0.21 * ppm), int(0.15 * ppm)))
    cam = intrinsics_from_fov(640, 480, np.radians(50))
    centre = np.array([0.105, 0.075, 0.0])
    frames = []
    for k in range(12):
        a = 2 * np.pi * k / 12
        # the board's own frame (OpenCV: x right, y down the printed image, z into the board): seen from -z
        pos = centre + np.array([0.22 * np.cos(a), 0.18 * np.sin(a), -0.30 - 0.06 * np.sin(2 * a)])
        R, t = look_at(pos, centre + np.array([0.01 * np.cos(3 * a), 0.01 * np.sin(3 * a), 0.0]))
        h, w = img.shape
        world = np.array([[0, 0, 0], [w / ppm, 0, 0], [w / ppm, h / ppm, 0], [0, h / ppm, 0]])
        canvas = np.full((480, 640), 255, np.uint8)
        _draw(canvas, img, project(world, cam, R, t))
        frames.append(cv2.cvtColor(canvas, cv2.COLOR_GRAY2RGB))
    clip = tmp_path / "board.mp4"
    write_video(clip, frames, 5, crf=10)
    out = tmp_path / "camera.yaml"
    assert main(["track", "--calibrate", str(clip), "--out", str(out)]) == 0
    assert "reprojection error" in capsys.readouterr().out
    got = load_camera(out)
    assert abs(got.K[0, 0] / cam.K[0, 0] - 1) < 0.02 and abs(got.K[1, 1] / cam.K[1, 1] - 1) < 0.02
    assert np.abs(got.K[:2, 2] - cam.K[:2, 2]).max() < 8
    few = tmp_path / "few.mp4"
    write_video(few, frames[:3], 5, crf=10)
    assert main(["track", "--calibrate", str(few), "--out", str(tmp_path / "c2.yaml")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "needs 5 views" in err and not (tmp_path / "c2.yaml").exists()


def test_fit_video_needs_a_rig(tmp_path, capsys):
    clip = ROOT / "videos" / "basic.mp4"
    assert main(["fit", "--video", str(clip), "--base", str(ROOT / "configs" / "paper_basic.yaml"), "--free",
                 "platform.slope"]) == 2  # fmt: skip
    assert "--rig" in capsys.readouterr().err
    assert main(["track", str(clip), "--out", str(tmp_path / "r.csv")]) == 2
    assert "--rig" in capsys.readouterr().err and not (tmp_path / "r.csv").exists()


@pytest.mark.slow
def test_photo_folder_with_times(tmp_path, capsys):
    """A folder of photos (the paper's snapshots, say) with times.csv tracks like the clip it came from."""
    import cv2

    from pdm.io.video import read_frames

    video, rig_file = _write_synthetic(tmp_path)
    photos = tmp_path / "photos"
    photos.mkdir()
    lines = ["file,t [ms]"]
    for k, (t, g) in enumerate(read_frames(video)):
        cv2.imwrite(str(photos / f"img{k:03d}.png"), g)
        lines.append(f"img{k:03d}.png,{t * 1e3:.3f}")
    (photos / "times.csv").write_text("\n".join(lines) + "\n")
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["track", str(video), "--rig", str(rig_file), "--out", str(a)]) == 0
    assert main(["track", str(photos), "--rig", str(rig_file), "--out", str(b)]) == 0
    from pdm.io.measurements import read_trajectory

    ra, rb = read_trajectory(a), read_trajectory(b)
    np.testing.assert_allclose(rb.xy, ra.xy, atol=1e-9)
    np.testing.assert_allclose(rb.t, ra.t, atol=1e-5)  # the times file holds microseconds


def test_photo_folder_with_exif_times(tmp_path, capsys):
    """A folder of JPEG photos with EXIF DateTimeOriginal + SubSecTimeOriginal (no times.csv) tracks like the same
    photos with a times.csv; one photo without EXIF is refused with one line."""
    import shutil

    import cv2
    from PIL import Image

    from pdm.io.measurements import read_trajectory
    from pdm.io.video import read_frames

    video, rig_file = _write_synthetic(tmp_path)
    exif_dir, csv_dir = tmp_path / "exif", tmp_path / "csv"
    exif_dir.mkdir()
    lines = ["file,t [ms]"]
    for k, (t, g) in enumerate(read_frames(video)):
        ms = round(t * 1e3)
        im = Image.fromarray(cv2.cvtColor(g, cv2.COLOR_GRAY2RGB))
        ex = Image.Exif()
        ex.get_ifd(0x8769)[0x9003] = f"2026:12:16 10:00:{ms // 1000:02d}"
        ex.get_ifd(0x8769)[0x9291] = f"{ms % 1000:03d}"
        im.save(exif_dir / f"img{k:03d}.jpg", quality=95, exif=ex)
        lines.append(f"img{k:03d}.jpg,{ms}")
    shutil.copytree(exif_dir, csv_dir)
    (csv_dir / "times.csv").write_text("\n".join(lines) + "\n")
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["track", str(exif_dir), "--rig", str(rig_file), "--out", str(a)]) == 0
    assert main(["track", str(csv_dir), "--rig", str(rig_file), "--out", str(b)]) == 0
    ra, rb = read_trajectory(a), read_trajectory(b)
    np.testing.assert_allclose(ra.xy, rb.xy, atol=1e-9)
    np.testing.assert_allclose(ra.t, rb.t, atol=1e-9)
    capsys.readouterr()
    Image.open(exif_dir / "img005.jpg").save(exif_dir / "img005.jpg", quality=95)  # its EXIF dropped
    c = tmp_path / "c.csv"
    assert main(["track", str(exif_dir), "--rig", str(rig_file), "--out", str(c)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "times.csv" in err and "not in img005.jpg" in err, err
    assert not c.exists()


@pytest.mark.slow
def test_shipped_clip_fit_is_what_the_docs_say(capsys):
    """The README's "From a video" and docs/tracking.md quote the fit of the shipped clip: values and 95 % intervals
    as `pdm-sim fit --video` gives them (the rolling model; the clip was rendered at 2.7 deg, 30 mm)."""
    import json
    import math
    import re

    args = ["fit", "--video", str(ROOT / "videos" / "basic.mp4"), "--rig", str(RIG), "--base",
            str(ROOT / "configs" / "paper_basic.yaml"), "--free", "platform.slope", "--free", "object.r_small", "--json"]  # fmt: skip
    assert main(args) == 0
    r = json.loads(capsys.readouterr().out)
    slope, rs = math.degrees(r["params"]["platform.slope"]), r["params"]["object.r_small"] * 1e3
    (s_lo, s_hi), (r_lo, r_hi) = r["ci95"]["platform.slope"], r["ci95"]["object.r_small"]
    doc = (ROOT / "docs" / "tracking.md").read_text()
    quoted = (
        f"slope {slope:.4f} deg\n(95 % [{math.degrees(s_lo):.3f}, {math.degrees(s_hi):.3f}]) and r_small {rs:.3f} mm "
        f"(95 % [{r_lo * 1e3:.2f}, {r_hi * 1e3:.2f}];"
    )
    assert quoted in doc, quoted
    assert f"the fit gives {slope:.4f} deg and {rs:.3f} mm" in re.sub(r"\s+", " ", (ROOT / "README.md").read_text())
    assert s_lo < math.radians(2.7) < s_hi and r_lo < 0.030 < r_hi


def test_the_benchmark_numbers_quoted_are_the_records():
    """docs/tracking.md and benchmarks/README.md quote the 30-clip rider benchmark: its summary, recomputed from the
    records it wrote (benchmarks/records/tracking_riders_30.jsonl), gives those numbers."""
    import json
    import re
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from tracking import summarise

    recs = [
        json.loads(line)
        for line in (ROOT / "benchmarks" / "records" / "tracking_riders_30.jsonl").read_text().splitlines()
    ]
    s = summarise(recs)
    ok = [r for r in recs if "rms_mm" in r]
    rms = [r["rms_mm"] for r in ok]
    head = [r["rms_heading_deg"] for r in ok]
    doc = re.sub(r"\s+", " ", (ROOT / "docs" / "tracking.md").read_text())
    bench = re.sub(r"\s+", " ", (ROOT / "benchmarks" / "README.md").read_text())
    for text in (
        f"**{s['rms_mm_median']:.2f} mm rms** (median over clips; {min(rms):.2f}-{max(rms):.2f} mm)",
        f"**{s['rms_heading_deg_median']:.3f} deg** ({min(head):.3f}-{max(head):.3f} deg)",
        f"**{100 * s['tracked_in_view_all']:.1f} %** of the frames",
        f"({100 * s['both_in_view_all']:.1f} % with cards of both wheels), all {len(ok)} clips tracked",
        f"median {s['track_fps_median']:.0f} frames/s",
        f"median half-widths {100 * s['half_width_rel_platform.slope']:.2f} % and "
        f"{100 * s['half_width_rel_object.r_small']:.2f} %",
    ):
        assert text in doc, text
    cov = [round(s[f"coverage_{k}"] * len(ok)) for k in ("platform.slope", "object.r_small")]
    assert f"slope in {cov[0]} and r_small in {cov[1]} of the {len(recs)} clips" in doc
    for text in (
        f"median {s['rms_mm_median']:.2f} mm ({min(rms):.2f}-{max(rms):.2f} mm); {s['rms_mm_all']:.2f} mm rms of",
        f"median {s['rms_heading_deg_median']:.3f} deg ({min(head):.3f}-{max(head):.3f} deg)",
        f"{100 * s['tracked_in_view_all']:.1f} % of the in-view frames",
        f"{cov[0]}/{len(recs)} ({100 * s['coverage_platform.slope']:.1f} %) and {cov[1]}/{len(recs)}",
        f"slope {100 * s['half_width_rel_platform.slope']:.2f} %, r_small {100 * s['half_width_rel_object.r_small']:.2f} %",
        f"{s['render_s_per_frame_median']:.3f} s/frame",
    ):
        assert text in bench, text


def test_axle_line_is_the_rigs_straight_line():
    """Rig.axle_line: the shipped rig's four heights lie on one line (to their 0.01 mm figures) whose height at
    the small wheel's centre and tilt are the geometry's (30.47 mm, 2.015 deg: docs/tracking.md)."""
    rig = load_rig(RIG)
    h0, tilt = rig.axle_line()
    assert h0 == pytest.approx(30.474e-3, abs=0.01e-3) and np.degrees(tilt) == pytest.approx(2.015, abs=0.002)
    for t in rig.targets:
        assert abs(h0 + np.tan(tilt) * rig.axle_position(t) - t.height) < 0.006e-3
    one = rig._replace(targets=rig.targets[:1])
    assert one.axle_line() == (pytest.approx(rig.targets[0].height), 0.0)


def test_the_explained_clip_quoted_is_its_record():
    """benchmarks/README.md's table of where clip 8's slope error comes from quotes
    ``benchmarks/tracking.py --explain 8 --json`` (benchmarks/records/tracking_explain_clip8.json)."""
    import json
    import re

    rec = json.loads((ROOT / "benchmarks" / "records" / "tracking_explain_clip8.json").read_text())
    text = (ROOT / "benchmarks" / "README.md").read_text()
    bench = re.sub(r"\s+", " ", text)
    rows = {
        "tracked": "the tracked run",
        "tracked, true camera pose": "the same clip tracked with the true camera pose",
        "truth, no noise": "the renderer's truth at the tracked frames, no noise",
        "truth + 0.25 mm white noise": "the truth + 0.25 mm white noise",
    }
    for key, label in rows.items():
        err, hw = rec["fits"][key]["platform.slope"]
        row = next(line for line in text.splitlines() if line.startswith(f"| {label}"))
        assert row.endswith(f"| {100 * err:+.3f} % | {100 * hw:.3f} % |"), (key, row)
    assert f"scale error of only {100 * rec['scale_error']:+.3f} %" in bench


def test_the_diagonal_centre_experiment_quoted_is_its_record():
    """benchmarks/README.md's paragraph on the cards' position from the diagonals (tracking_riders_30_diag.jsonl)."""
    import json
    import re
    import sys

    sys.path.insert(0, str(ROOT / "benchmarks"))
    from tracking import summarise

    recs = [
        json.loads(x)
        for x in (ROOT / "benchmarks" / "records" / "tracking_riders_30_diag.jsonl").read_text().splitlines()
    ]
    s = summarise(recs)
    n = len(recs)
    miss = [
        abs(f["value"] - f["truth"]) / f["truth"]
        for f in (r["fit"]["platform.slope"] for r in recs)
        if not f["ci95"][0] <= f["truth"] <= f["ci95"][1]
    ]
    bench = re.sub(r"\s+", " ", (ROOT / "benchmarks" / "README.md").read_text())
    text = (
        f"covered {round(s['coverage_platform.slope'] * n)}/{n} and {round(s['coverage_object.r_small'] * n)}/{n}, "
        f"but with the slope's errors alike (median {100 * s['error_rel_median_platform.slope']:.3f} %, misses up to "
        f"{100 * max(miss):.2f} %) and wider intervals (median {100 * s['half_width_rel_platform.slope']:.2f} %), at a "
        f"worse position (median {s['rms_mm_median']:.2f} mm, worst clip {s['rms_mm_worst']:.2f} mm) and heading "
        f"({s['rms_heading_deg_median']:.3f} deg)"
    )
    assert text in bench, text


def test_rig_yaml_reads_back_as_the_rig(tmp_path):
    """pdm.io.rig.rig_yaml -> load_rig is the identity (to float rounding through mm), for the shipped rig and for
    one with a distorted camera, no pose and face targets."""
    from pdm.io.rig import rig_yaml
    from pdm.vision.rig import Target

    shipped = load_rig(RIG)
    faces = shipped._replace(
        targets=(Target(10, 0.036, "small", 0.02998, 0.01399), Target(13, 0.046, "big", 0.03748, 0.01399, "inner")),
        camera=shipped.camera._replace(dist=np.array([0.1, -0.02, 0.001, 0.0, 0.003])),
        pose=None,
    )
    for k, rig in enumerate((shipped, faces)):
        f = tmp_path / f"rig{k}.yaml"
        f.write_text(rig_yaml(rig))
        back = load_rig(f)
        assert back.dictionary == rig.dictionary and back.axle_length == pytest.approx(rig.axle_length, rel=1e-12)
        assert [m.id for m in back.markers] == [m.id for m in rig.markers]
        np.testing.assert_allclose([m.center for m in back.markers], [m.center for m in rig.markers], rtol=1e-12)
        for a, b in zip(back.targets, rig.targets):
            assert (a.id, a.wheel, a.face, a.mount) == (b.id, b.wheel, b.face, b.mount)
            np.testing.assert_allclose([a.size, a.height, a.offset, a.lift], [b.size, b.height, b.offset, b.lift])
        np.testing.assert_allclose(back.camera.K, rig.camera.K, rtol=1e-12)
        np.testing.assert_allclose(back.camera.dist, rig.camera.dist)
        assert (back.pose is None) == (rig.pose is None) and back.render == rig.render
        if rig.pose is not None:
            np.testing.assert_allclose(back.pose.position, rig.pose.position, rtol=1e-12)
