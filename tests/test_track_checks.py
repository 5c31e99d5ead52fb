"""The tracker's checks of its rig and clip (pdm.vision.checks, issue 29): each mistake of the issue's table made
on the fly -- in the rig the tracker is given, or in the clip's detections and times -- is refused (or flagged)
with one line naming what is off and by how much; the clean clip is neither. Tracking a 36-frame synthetic clip
takes 2-5 s of CPU here, so those tests are marked slow (``-m slow``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_track import _synthetic_clip, _write_synthetic

from pdm.cli import main
from pdm.core.errors import ConfigError
from pdm.io.rig import load_rig
from pdm.vision import checks
from pdm.vision.camera import look_at
from pdm.vision.detect import Detections
from pdm.vision.rig import intrinsics_from_fov
from pdm.vision.track import track

ROOT = Path(__file__).resolve().parents[1]
RIG = ROOT / "rigs" / "basic.yaml"


@pytest.fixture(scope="module")
def clip():
    """Exact detections of the shipped rig from its camera (the object rolling on a circle after 10 frames),
    with 0.05 px of corner noise."""
    rig = load_rig(RIG)
    cam = intrinsics_from_fov(1280, 720, np.radians(40))
    R, t = look_at(rig.pose.position, rig.pose.look_at)
    dets, truth = _synthetic_clip(rig, cam, R, t, n=36, noise_px=0.05, seed=3)
    return rig, cam, dets, truth


def _checked(dets, rig, cam, diffs=None):
    tr = track(dets, rig, cam, "clip")
    return tr, checks.check(dets, tr, rig, cam, diffs, "clip")


def _refused(found, check, *needles):
    bad = [f for f in found if f.refuse]
    assert bad and bad[0].check == check, found
    msg = bad[0].message
    assert "\n" not in msg and all(n in msg for n in needles), msg
    return bad[0]


@pytest.mark.slow
def test_the_clean_clip_is_neither_refused_nor_flagged(clip):
    rig, cam, dets, _ = clip
    _tr, found = _checked(dets, rig, cam)
    assert found == ()


def _moved(rig, ids_centres):
    return rig._replace(
        markers=tuple(m._replace(center=ids_centres.get(m.id, m.center)) for m in rig.markers),
    )


@pytest.mark.slow
def test_swapped_marker_centres_are_named(clip):
    rig, cam, dets, _ = clip
    bad = _moved(rig, {0: rig.markers[1].center, 1: rig.markers[0].center})
    f = _refused(_checked(dets, bad, cam)[1], "markers", "marker 0", "marker 1", "swapped")
    assert f.shift > 0.02  # the issue measured 313 mm rms (the shipped clip: 551 mm, benchmarks/README.md)


@pytest.mark.slow
def test_a_marker_measured_20_mm_off_is_named_with_its_offset(clip):
    rig, cam, dets, _ = clip
    m = rig.markers[2]
    bad = _moved(rig, {m.id: (m.center[0] + 0.02, m.center[1])})
    f = _refused(_checked(dets, bad, cam)[1], "markers", f"marker {m.id}", "20.0 mm from its stated centre")
    assert f.shift > checks.ACCURACY


@pytest.mark.slow
def test_a_wrong_fovy_is_refused_with_the_clips_focal_length(clip):
    rig, cam, dets, _ = clip
    wrong = intrinsics_from_fov(1280, 720, np.radians(45))
    f = _refused(_checked(dets, rig, wrong)[1], "intrinsics", f"fx {cam.K[0, 0]:.0f}", "fovy 45.00 deg")
    assert f.shift > checks.ACCURACY


@pytest.mark.slow
@pytest.mark.parametrize("k1", [-0.3, 0.2])
def test_a_distortion_the_lens_does_not_have_is_refused(clip, k1):
    rig, cam, dets, _ = clip
    wrong = cam._replace(dist=np.array([k1, 0, 0, 0, 0.0]))
    _refused(_checked(dets, rig, wrong)[1], "intrinsics", f"fy 989 px (fovy 40.00 deg) and k1 {k1:+.3f}")


def test_an_absurd_distortion_is_refused_when_the_rig_is_read(tmp_path, capsys):
    cam = intrinsics_from_fov(1280, 720, np.radians(40))
    assert checks.distortion_problem(cam) is None
    assert checks.distortion_problem(cam._replace(dist=np.array([-0.3, 0.1, 0, 0, 0.0]))) is None
    assert "no lens" in checks.distortion_problem(cam._replace(dist=np.array([100.0, 0, 0, 0, 0])))
    assert "folds" in checks.distortion_problem(cam._replace(dist=np.array([-4.0, 0, 0, 0, 0])))
    # a calibration's k3 that turns back only beyond the inscribed circle (the board never went there): read
    assert checks.distortion_problem(cam._replace(dist=np.array([-0.06, 1.05, 0, 0, -4.8]))) is None
    f = tmp_path / "rig.yaml"
    f.write_text(RIG.read_text().replace("fovy: 40 deg", "fovy: 40 deg\n  distortion: [100, 0, 0, 0]"))
    with pytest.raises(ConfigError, match=r"camera.distortion.*no lens"):
        load_rig(f)


@pytest.mark.slow
def test_a_wrong_axle_length_is_refused_with_the_clips_spacing(clip):
    rig, cam, dets, _ = clip
    f = _refused(_checked(dets, rig._replace(axle_length=0.300), cam)[1], "geometry", "axle_length", "300.0 mm")
    assert "213." in f.message and f.shift > checks.ACCURACY


@pytest.mark.slow
def test_target_heights_too_high_are_refused(clip):
    """Every height 10 mm too high: the viewing rays meet the cards' planes nearer the camera, the cards' spacing
    along the axle shrinks by (c_z - h') / (c_z - h) (1.3 % here), which the check reads back as the heights' error."""
    rig, cam, dets, _ = clip
    bad = rig._replace(targets=tuple(t._replace(height=t.height + 0.01) for t in rig.targets))
    f = _refused(_checked(dets, bad, cam)[1], "geometry", "target heights", "too high")
    assert abs(float(f.message.split("every height were ")[1].split(" mm")[0]) - 10.0) < 1.0


@pytest.mark.slow
def test_a_wrong_offset_is_named(clip):
    rig, cam, dets, _ = clip
    tg = list(rig.targets)
    tg[2] = tg[2]._replace(offset=tg[2].offset + 0.02)  # the small wheel's inner card, 20 mm off
    f = _refused(_checked(dets, rig._replace(targets=tuple(tg)), cam)[1], "geometry", f"target {tg[2].id} offset")
    assert "53.0 mm from its wheel's centre, the rig says 73.0 mm" in f.message


def test_an_inner_card_beyond_the_other_wheel_is_refused_when_read(tmp_path):
    f = tmp_path / "rig.yaml"
    f.write_text(RIG.read_text().replace("offset: 53 mm", "offset: 300 mm"))
    with pytest.raises(ConfigError, match=r"targets\[2\].offset.*between the wheels"):
        load_rig(f)


# --- the time stamps against the motion -------------------------------------------------------------------


def _retimed(dets, ts):
    return [Detections(float(t), d.ids, d.corners) for d, t in zip(dets, ts)]


@pytest.mark.slow
def test_repeated_frames_are_refused(clip):
    rig, cam, dets, _ = clip
    frames, diffs = [], []
    for k, d in enumerate(dets):
        frames.append(d)
        diffs.append(3.0)
        if k > 20 and k % 5 == 0:  # shown twice, the time going on
            frames.append(d)
            diffs.append(0.0)
    ds = _retimed(frames, np.arange(len(frames)) / 30.0 - 10 / 30)
    _refused(_checked(ds, rig, cam, np.array(diffs))[1], "times", "stutters", "frames 26, 32")
    # the same frames with their images changing (diffs of moving frames): the motion alone is not enough
    _tr, found = _checked(ds, rig, cam, np.full(len(ds), 3.0))
    assert not any(f.check == "times" and "stutter" in f.message for f in found)


@pytest.mark.slow
def test_swapped_frames_and_a_backwards_clip_are_refused(clip):
    rig, cam, dets, _ = clip
    ts = [d.t for d in dets]
    sw = list(dets)
    sw[25], sw[26] = sw[26], sw[25]
    _refused(_checked(_retimed(sw, ts), rig, cam)[1], "times", "frames 25 and 26 are out of order")
    back = _retimed(dets[::-1], [d.t for d in dets])
    _refused(_checked(back, rig, cam)[1], "times", "slows down", "backwards")


@pytest.mark.slow
@pytest.mark.parametrize(
    "factor,needle", [(0.01, "more than g"), (30.0, "less than 0.005 m/s^2"), (1000.0, "less than 0.005")]
)
def test_a_frame_rate_inconsistent_with_the_release_is_refused(clip, factor, needle):
    rig, cam, dets, _ = clip
    ts = np.array([d.t for d in dets]) * factor
    _refused(_checked(_retimed(dets, ts), rig, cam)[1], "times", needle, "accelerates from rest")


@pytest.mark.slow
def test_gaps_are_flagged_and_a_huge_one_refused(clip, tmp_path):
    from pdm.io.tracking import tracked_csv

    rig, cam, dets, _ = clip
    ts = np.array([d.t for d in dets])
    small = ts + np.where(np.arange(len(ts)) >= 30, 0.5, 0.0)
    tr, found = _checked(_retimed(dets, small), rig, cam)
    assert [f.refuse for f in found] == [False] and "gap" in found[0].message and "frames 29 and 30" in found[0].message
    csv = tracked_csv(tr._replace(findings=found), "clip.mp4")
    assert "# flag: times: 1 gap(s)" in csv
    year = ts + np.where(np.arange(len(ts)) >= 30, 3.15e7, 0.0)
    _refused(_checked(_retimed(dets, year), rig, cam)[1], "times", "more than a run can")
    back = ts.copy()
    back[20] = back[18]
    with pytest.raises(ConfigError):  # times not increasing: the release fit or the check refuses
        tr = track(_retimed(dets, back), rig, cam, "clip")
        bad = [f for f in checks.check(_retimed(dets, back), tr, rig, cam) if f.refuse]
        raise ConfigError("clip", "", bad[0].message)


# --- through the CLI, on clips drawn on the fly ------------------------------------------------------------


@pytest.mark.slow
def test_a_stuttering_clip_is_refused_through_the_cli(tmp_path, capsys):
    import av

    from pdm.io.video import write_video

    video, rig_file = _write_synthetic(tmp_path, n_frames=40)
    with av.open(str(video)) as c:
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    stutter = []
    for k, f in enumerate(frames):
        stutter.append(f)
        if k > 20 and k % 4 == 0:
            stutter.append(f)
    bad = tmp_path / "stutter.mp4"
    write_video(bad, stutter, 30, crf=10)
    out = tmp_path / "run.csv"
    assert main(["track", str(bad), "--rig", str(rig_file), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "stutters" in err and not out.exists(), err


@pytest.mark.slow
def test_the_shipped_clip_stays_clean(tmp_path, capsys):
    """The false-alarm check: videos/basic.mp4 with rigs/basic.yaml is neither refused nor flagged."""
    import json

    out = tmp_path / "run.csv"
    assert main(["track", str(ROOT / "videos" / "basic.mp4"), "--rig", str(RIG), "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["flags"] == []
    assert "# flag:" not in out.read_text()


def test_photos_are_ordered_by_time_not_name(tmp_path):
    import cv2

    from pdm.io.video import read_frames

    folder = tmp_path / "photos"
    folder.mkdir()
    for k in (8, 9, 10, 11):
        cv2.imwrite(str(folder / f"frame_{k}.png"), np.full((16, 16), 20 * k, np.uint8))
    (folder / "times.csv").write_text(
        "file,t [s]\n"
        + "".join(f"frame_{k},{k / 10}\n".replace(f"frame_{k},", f"frame_{k}.png,") for k in (8, 9, 10, 11))
    )
    got = list(read_frames(folder))
    assert [round(t, 6) for t, _ in got] == [0.8, 0.9, 1.0, 1.1]
    assert [int(g[0, 0]) for _, g in got] == [160, 180, 200, 220]  # frame_9 before frame_10
    (folder / "times.csv").write_text("file,t\n" + "".join(f"frame_{k}.png,{k * 100}\n" for k in (8, 9, 10, 11)))
    with pytest.raises(ConfigError, match="must name its unit"):
        list(read_frames(folder))
    assert len(list(read_frames(folder, timed=False))) == 4  # a calibration needs no times


def test_a_fifo_or_a_device_is_not_said_to_be_missing(tmp_path, capsys):
    import os

    fifo = tmp_path / "clip.mp4"
    os.mkfifo(fifo)
    for src in (fifo, Path("/dev/zero")):
        assert main(["track", str(src), "--rig", str(RIG), "--out", str(tmp_path / "r.csv")]) == 2
        err = capsys.readouterr().err
        assert "not a regular file" in err and "does not exist" not in err


def test_overlay_never_overwrites_the_input_clip(tmp_path, capsys):
    import shutil

    clip = tmp_path / "basic.mp4"
    shutil.copy(ROOT / "videos" / "basic.mp4", clip)
    before = clip.read_bytes()
    for flags in ([], ["--overwrite"]):
        args = ["track", str(clip), "--rig", str(RIG), "--out", str(tmp_path / "r.csv"), "--overlay", str(clip)]
        assert main(args + flags) == 2
        assert "input clip" in capsys.readouterr().err or not flags
    assert clip.read_bytes() == before and not (tmp_path / "r.csv").exists()


def test_calibration_from_identical_views_is_refused(tmp_path, capsys):
    import cv2
    from test_track import _draw

    from pdm.io.video import write_video
    from pdm.vision.calibrate import Board, make_board
    from pdm.vision.camera import project

    board = Board((7, 5), 0.03, 0.022)
    ppm = 4000
    img = make_board(board).generateImage((int(0.21 * ppm), int(0.15 * ppm)))
    cam = intrinsics_from_fov(640, 480, np.radians(50))
    centre = np.array([0.105, 0.075, 0.0])
    R, t = look_at(centre + np.array([0.05, 0.03, -0.33]), centre)
    h, w = img.shape
    world = np.array([[0, 0, 0], [w / ppm, 0, 0], [w / ppm, h / ppm, 0], [0, h / ppm, 0]])
    canvas = np.full((480, 640), 255, np.uint8)
    _draw(canvas, img, project(world, cam, R, t))
    clip = tmp_path / "board.mp4"
    write_video(clip, [cv2.cvtColor(canvas, cv2.COLOR_GRAY2RGB)] * 12, 5, crf=10)
    out = tmp_path / "camera.yaml"
    assert main(["track", "--calibrate", str(clip), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "1 distinct angle" in err and not out.exists(), err


# --- the renderer: what it cannot draw is refused before any work -----------------------------------------


@pytest.fixture(scope="module")
def params():
    from pdm.io.config import load_config

    return load_config(ROOT / "configs" / "paper_basic.yaml")


@pytest.mark.parametrize(
    "change,needle",
    [
        (lambda r: r._replace(camera=r.camera._replace(dist=np.array([0.05, 0, 0, 0, 0]))), "distortion"),
        (lambda r: r._replace(camera=r.camera._replace(K=r.camera.K * [[1.02], [1], [1]])), "fx"),
        (lambda r: r._replace(camera=r.camera._replace(K=r.camera.K + np.diag([0, 0, 0.0]) + [[0, 0, 20], [0] * 3, [0] * 3])), "principal"),
        (lambda r: r._replace(camera=intrinsics_from_fov(1281, 720, np.radians(40))), "must be even"),
        (lambda r: r._replace(camera=intrinsics_from_fov(8192, 8192, np.radians(40))), "4096 x 4096"),
        (lambda r: r._replace(pose=r.pose._replace(position=(-0.8, -0.55, -0.05))), "under the platform"),
        (lambda r: r._replace(pose=r.pose._replace(position=(0.1, 0.0, 0.03))), "inside the object"),
        (lambda r: r._replace(pose=r.pose._replace(look_at=(-1.6, -1.4, 1.7))), "sees none of the platform markers"),
        (lambda r: r._replace(render=r.render._replace(fps=30.0, blur=16)), "to render"),
    ],
)  # fmt: skip
def test_render_refusals(params, change, needle):
    from pdm.report.rendering import check_render

    rig = change(load_rig(RIG))
    duration = 600.0 if needle == "to render" else 2.5
    with pytest.raises(ConfigError, match=needle) as e:
        check_render(rig, rig.camera, rig.pose, params, duration)
    assert "\n" not in str(e.value)


def test_render_estimate_and_mujoco_gl(params, monkeypatch):
    from pdm.report.rendering import check_render, render_work

    rig = load_rig(RIG)
    work = check_render(rig, rig.camera, rig.pose, params, 600.0)  # 18,000 frames: allowed, with an estimate
    assert work.frames == 9 + 18001 and 40 * 60 < work.seconds < 60 * 60
    assert render_work(rig, rig.camera, 2.5).frames == 85  # the shipped clip's frames
    monkeypatch.setenv("MUJOCO_GL", "foo")
    with pytest.raises(ConfigError, match="MUJOCO_GL: 'foo'"):
        check_render(rig, rig.camera, rig.pose, params, 2.5)


def test_rig_and_config_camera_limits(tmp_path, capsys):
    f = tmp_path / "rig.yaml"
    f.write_text(RIG.read_text().replace("lead_in: 0.3 s", "lead_in: 1e6 s"))
    with pytest.raises(ConfigError, match=r"lead_in.*0 to 60 s"):
        load_rig(f)
    from pdm.io.config import load_config

    cfg = tmp_path / "cfg.yaml"
    cfg.write_text((ROOT / "configs" / "paper_basic.yaml").read_text() + "camera: {width: 0}\n")
    with pytest.raises(ConfigError, match=r"cfg.yaml camera.width"):
        load_config(cfg)  # refused when not rendering too


from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@settings(derandomize=True, max_examples=40, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(dist=st.lists(st.floats(-100, 100, allow_nan=False), min_size=4, max_size=5))
def test_rig_distortion_reader_never_crashes(tmp_path, dist):
    """Any distortion list in a rig file: a Rig whose distortion is a lens (monotone out to the image's corner),
    or one ConfigError line naming the field."""
    f = tmp_path / "rig.yaml"
    f.write_text(RIG.read_text().replace("fovy: 40 deg", f"fovy: 40 deg\n  distortion: {[float(x) for x in dist]}"))
    try:
        rig = load_rig(f)
    except ConfigError as e:
        assert "\n" not in str(e) and "camera.distortion" in str(e)
    else:
        assert checks.distortion_problem(rig.camera) is None


def test_the_fault_table_quoted_is_its_record():
    """benchmarks/README.md's issue-29 table and docs/tracking.md's clean-clip numbers are those of
    ``benchmarks/tracking_faults.py --json`` (benchmarks/records/tracking_faults.json); the thresholds quoted are
    the module's."""
    import json
    import re

    rec = json.loads((ROOT / "benchmarks" / "records" / "tracking_faults.json").read_text())
    text = (ROOT / "benchmarks" / "README.md").read_text()
    section = text[text.index("## Issue 29") : text.index("## Fabrication tolerances")]
    for r in rec["records"][1:]:
        row = next(line for line in section.splitlines() if line.startswith(f"| {r['what']} |"))
        assert f"| {r['outcome']} |" in row, row
        msg = r["message"] if isinstance(r["message"], str) else "; ".join(r["message"])
        if "the path would be" in msg:
            assert "the path would be " + msg.split("the path would be ")[1].split(" off")[0] in row, row
        if r["path_rms_mm"] is not None:
            assert f"{r['path_rms_mm']:.2f} mm rms" in row, row
    s = rec["summary"]
    assert s["clean_clip"] == "clean" and s["silent_over_1mm"] == ["heights_10mm"]
    assert f"{s['refused']} of {s['rows']} refused, {s['flagged']} flagged, {s['silent']} silent" in section
    cm = s["clean_measures"]
    doc = re.sub(r"\s+", " ", (ROOT / "docs" / "tracking.md").read_text())
    for quoted in (
        f"at most {max(cm['marker_offset_mm'].values()):.2f} mm",
        f"scale {cm['focal_scale']:.4f} +/- {cm['focal_scale_sd']:.4f}, k1 {cm['k1']:+.3f} +/- {cm['k1_sd']:.3f}",
        f"shipped clip: {cm['along_axle_mm']['12']:.2f} mm",
        f"shipped clip: {cm['release_accel']:.3f} m/s^2",
        f"{s['refused']} of {s['rows']} refused",
    ):
        assert quoted in doc, quoted
    rf = s["refine_intrinsics"]
    for quoted in (
        f"fx {rf['fovy_45']['fx']:.1f} px +/- ",
        f"the path {rf['fovy_45']['path_rms_mm']:.2f} mm rms from the clean run's",
        f"k1 is refined to {rf['k1_-0.3']['k1']:.3f}",
        f"the path is {rf['k1_-0.3']['path_rms_mm']:.2f} mm rms from the clean run's",
    ):
        assert quoted in doc, quoted
    for name, value in (("MARKER_OFF", "3 mm"), ("GEOM_OFF", "3 mm"), ("HEIGHT_SCALE", "0.4 %"), ("ACCURACY", "1 mm")):
        assert f"{value} (`{name}`)" in doc or f"**{value}** (the tracking's stated accuracy, `{name}`)" in doc, name
    assert checks.MARKER_OFF == 3e-3 and checks.GEOM_OFF == 3e-3 and checks.HEIGHT_SCALE == 0.004
    assert checks.ACCURACY == 1e-3 and checks.ACC_MIN == 0.005 and checks.RUN_MAX == 600.0


def test_flags_reach_the_fit_report(tmp_path):
    """A flag in a tracked CSV's header is read back (pdm.io.tracking.tracked_flags) and stated in the fit's
    report.md beside the fit that used the data."""
    import types

    from test_track_overlay import _fake_track

    from pdm.io.tracking import tracked_csv, tracked_flags
    from pdm.report.fit import _tracking_flags

    tr = _fake_track()._replace(findings=(checks.Finding("times", "times: 1 gap(s) in the time stamps", False),))
    csv = tmp_path / "run.csv"
    csv.write_text(tracked_csv(tr, "clip.mp4"))
    assert tracked_flags(csv) == ["times: 1 gap(s) in the time stamps"]
    assert tracked_flags(tmp_path / "missing.csv") == []
    d = types.SimpleNamespace(kind="trajectory", data=types.SimpleNamespace(source=str(csv)))
    lines = _tracking_flags(types.SimpleNamespace(problem=types.SimpleNamespace(datasets=[d])))
    assert "- tracking flag (run.csv): times: 1 gap(s) in the time stamps" in lines


@pytest.mark.slow
def test_a_moving_camera_tracked_per_frame_is_not_refused(clip):
    """--per-frame: the checks that need a fixed camera stand aside, the others compare per-frame paths."""
    rig, cam, dets, _ = clip
    R2, t2 = look_at((-0.75, -0.55, 0.85), rig.pose.look_at)
    moved, _ = _synthetic_clip(rig, cam, R2, t2, n=36, noise_px=0.05, seed=3)
    both = dets[:18] + moved[18:]
    tr = track(both, rig, cam, "clip", per_frame=True)
    assert tr.camera.moving and checks.check(both, tr, rig, cam) == ()


def test_the_clean_benchmark_clips_quoted_are_their_record():
    """benchmarks/README.md: 6 of the 30-clip benchmark's clips tracked with the checks, none refused, none flagged
    (benchmarks/records/tracking_checks_clean6.jsonl)."""
    import json
    import re

    recs = [
        json.loads(x)
        for x in (ROOT / "benchmarks" / "records" / "tracking_checks_clean6.jsonl").read_text().splitlines()
    ]
    assert len(recs) == 6 and all("error" not in r and r["flags"] == [] for r in recs)
    rms = [r["rms_mm"] for r in recs]
    cam = [r["camera"] for r in recs]
    bench = re.sub(r"\s+", " ", (ROOT / "benchmarks" / "README.md").read_text())
    assert "**none refused, none flagged** in 6 of 6" in bench
    assert f"tracked at {min(rms):.2f}-{max(rms):.2f} mm rms" in bench
    before = [
        json.loads(x) for x in (ROOT / "benchmarks" / "records" / "tracking_riders_30.jsonl").read_text().splitlines()
    ][:6]
    assert np.allclose([b["rms_mm"] for b in before], rms, rtol=1e-4)  # "as before the checks"
    el = [c["elevation_deg"] for c in cam]
    assert f"{min(el):.0f}-{max(el):.0f} deg elevation" in bench


@pytest.mark.slow
def test_refine_intrinsics_recovers_the_focal_length(clip):
    """--refine-intrinsics: a rig at fovy 45 deg for a 40 deg clip gets the clip's focal length back from the
    platform (k1 kept: not told apart from the rig's), stated as a flag; too few markers refused."""
    rig, cam, dets, _ = clip
    wrong = intrinsics_from_fov(1280, 720, np.radians(45))
    est, flag = checks.refine_intrinsics(dets, rig, wrong, "clip")
    assert abs(est.K[0, 0] / cam.K[0, 0] - 1) < 0.002 and est.dist[0] == 0.0
    assert not flag.refuse and "intrinsics refined from the platform" in flag.message and "k1 the rig's" in flag.message
    few = rig._replace(markers=rig.markers[:3] + tuple(m._replace(id=40 + k) for k, m in enumerate(rig.markers[3:])))
    with pytest.raises(ConfigError, match="needs four platform markers"):
        checks.refine_intrinsics(dets, few, wrong, "clip")


@settings(derandomize=True, max_examples=40, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(
    axle=st.floats(0.0005, 12.0, allow_nan=False),
    inner=st.floats(0.0, 1.2, allow_nan=False),
    lead=st.one_of(st.floats(-5.0, 1e7, allow_nan=False), st.just(float("nan"))),
)
def test_rig_geometry_reader_never_crashes(tmp_path, axle, inner, lead):
    """Any axle_length, inner card offset and lead-in in a rig file: a Rig whose inner cards sit between the
    wheels and whose lead-in is at most 60 s, or one ConfigError line naming the file."""
    f = tmp_path / "rig.yaml"
    text = RIG.read_text().replace("axle_length: 213 mm", f"axle_length: {axle * 1e3!r} mm")
    text = text.replace("offset: 53 mm", f"offset: {inner * 1e3!r} mm").replace(
        "lead_in: 0.3 s", f"lead_in: {lead!r} s"
    )
    try:
        rig = load_rig(f)
    except ConfigError as e:
        assert "\n" not in str(e) and "rig.yaml" in str(e)
    else:
        assert all(t.offset < rig.axle_length for t in rig.targets if t.face == "inner")
        assert 0 <= rig.render.lead_in <= 60
