"""The issue-29 table of user mistakes, retried on the shipped clip and rig: does the tracker refuse, flag or stay
silent, and how far off is the path it writes (recorded in benchmarks/README.md, "Issue 29").

    python benchmarks/tracking_faults.py [--json]

Each row makes one mistake -- in the rig file (written to a temporary folder and read by ``pdm.io.rig.load_rig``),
in the clip's frames or time stamps (the shipped clip's detections, reordered or retimed as the mistake would
have them), in a photo folder's times.csv, or in the camera the renderer is asked to draw -- and runs the same
path as ``pdm-sim track`` (``load_rig``, ``pdm.vision.track.track``, ``pdm.vision.checks.check``; the renderer's
``check_render``). Outcome: ``refused`` (exit 2, with the line), ``flagged`` (written, with the flags) or
``silent``; for a written path its error [mm, rms and max] against the clean run's path at the same frames (the
clean run is 0.21 mm rms from the renderer's truth, issue 29). ``--json`` prints one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from _machine import machine  # noqa: E402

CLIP, RIG = ROOT / "videos" / "basic.mp4", ROOT / "rigs" / "basic.yaml"


def _heights(text: str, dz: float) -> str:
    for h in ("28.68", "39.76", "32.34", "36.10"):
        text = text.replace(f"height: {h} mm", f"height: {float(h) + dz:.2f} mm")
    return text


RIG_ROWS = {  # name: (what the user got wrong, rig text -> wrong rig text)
    "swapped_markers": (
        "two platform markers' centres swapped in the rig file",
        lambda s: s.replace("center: [400 mm, -150 mm]", "center: [@]")
        .replace("center: [400 mm, 300 mm]", "center: [400 mm, -150 mm]")
        .replace("center: [@]", "center: [400 mm, 300 mm]"),
    ),
    "marker_20mm": ("one marker's centre measured 20 mm off", lambda s: s.replace("[400 mm, 750 mm]", "[420 mm, 750 mm]")),
    "axle_300": ("rig axle_length 300 mm for a 213 mm object", lambda s: s.replace("axle_length: 213 mm", "axle_length: 300 mm")),
    "heights_10mm": ("every target height 10 mm too high", lambda s: _heights(s, 10.0)),
    "inner_300": ("inner rider offsets 300 mm (beyond the other wheel)", lambda s: s.replace("offset: 53 mm", "offset: 300 mm")),
    "fovy_45": ("camera fovy 45 deg for a 40 deg clip", lambda s: s.replace("fovy: 40 deg", "fovy: 45 deg")),
    "k1_-0.3": (
        "a distortion the clip does not have (k1 -0.3)",
        lambda s: s.replace("fovy: 40 deg", "fovy: 40 deg\n  distortion: [-0.3, 0, 0, 0]"),
    ),
    "k1_-0.1": (
        "a milder distortion the clip does not have (k1 -0.1: a lens, so read, and checked against the clip)",
        lambda s: s.replace("fovy: 40 deg", "fovy: 40 deg\n  distortion: [-0.1, 0, 0, 0]"),
    ),
    "k1_100": ("an absurd k1 = 100", lambda s: s.replace("fovy: 40 deg", "fovy: 40 deg\n  distortion: [100, 0, 0, 0]")),
}  # fmt: skip


def _clip_rows(dets, diffs):
    """name: (what the user got wrong, detections, image differences) made from the shipped clip's."""
    from pdm.vision.detect import Detections

    t = np.array([d.t for d in dets])

    def retimed(ds, ts):
        return [Detections(float(x), d.ids, d.corners) for d, x in zip(ds, ts)]

    rows = {}
    st, sd = [], []
    for k, d in enumerate(dets):
        st.append(d)
        sd.append(diffs[k])
        if k > 12 and k % 3 == 0:  # shown twice, the time going on
            st.append(d)
            sd.append(0.0)
    rows["stutter"] = (
        "a stuttering clip (frames shown twice, time going on)",
        retimed(st, np.arange(len(st)) / 30),
        sd,
    )
    sw = list(dets)
    sw[50], sw[51] = sw[51], sw[50]
    rows["swapped_frames"] = ("two frames swapped", retimed(sw, t), diffs)
    rows["backwards"] = ("a clip played backwards", retimed(dets[::-1], t), diffs)
    rows["fps_x100"] = ("time stamps 100x too fast (3000 fps)", retimed(dets, t / 100), diffs)
    rows["fps_/30"] = ("time stamps 30x too slow", retimed(dets, t * 30), diffs)
    gap = t + np.where(np.arange(len(t)) >= 60, 3.15e7, 0.0)
    rows["year_gap"] = ("a one-year gap between two photos", retimed(dets, gap), diffs)
    return rows


def _outcome(fn):
    """(outcome, message or flags, Track or None) of one attempt."""
    from pdm.core.errors import ConfigError

    try:
        tr = fn()
    except ConfigError as e:
        return "refused", str(e), None
    return ("flagged" if tr.findings else "silent"), [f.message for f in tr.findings], tr


def _error(tr, clean):
    """rms and max [mm] of the path against the clean run's at the frames both wrote (frame index and time)."""
    if tr is None:
        return None, None
    common, ia, ib = np.intersect1d(tr.frame, clean.frame, return_indices=True)
    if len(common) == 0:
        return None, None
    e = np.linalg.norm(tr.xy[ia] - clean.xy[ib], axis=1) * 1e3
    return float(np.sqrt(np.mean(e**2))), float(e.max())


def clean_measures(dets, tr, rig) -> dict:
    """What the checks measure on the clean clip (their noise, behind the thresholds of docs/tracking.md): each
    platform marker's offset from the others' pose [mm], the focal scale and k1 the platform gives with their
    sigmas, each target's median place along the axle less the rig's [mm], the release's acceleration [m/s^2]."""
    from pdm.vision import checks
    from pdm.vision.camera import rays_to_plane, undistort
    from pdm.vision.detect import square_center

    corners = checks._median_corners(dets, rig)
    ms = checks._consistent([m for m in rig.markers if m.id in corners], corners, rig.camera)
    R, t, rms = checks._pose(ms, corners, rig.camera)
    off = {}
    for m in ms:
        c = rays_to_plane(square_center(undistort(corners[m.id], rig.camera))[None], rig.camera, R, t, 0.0)[0, :2]
        off[str(m.id)] = float(np.linalg.norm(c - m.center) * 1e3)
    s, k1, sd_s, sd_k1, _ = checks._refit(ms, corners, rig.camera)
    along = np.nanmedian(checks._along(tr, rig), axis=0) * 1e3
    return {
        "marker_offset_mm": off,
        "platform_rms_px": rms,
        "focal_scale": s,
        "focal_scale_sd": sd_s,
        "k1": k1,
        "k1_sd": sd_k1,
        "along_axle_mm": {str(tg.id): (None if not np.isfinite(a) else float(a)) for tg, a in zip(rig.targets, along)},
        "release_accel": tr.accel,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from pdm.core.errors import ConfigError
    from pdm.io.config import load_config
    from pdm.io.rig import load_rig
    from pdm.io.tracking import detect_clip
    from pdm.report.rendering import check_render
    from pdm.vision.checks import check
    from pdm.vision.track import track

    start = time.perf_counter()
    rig = load_rig(RIG)
    dets, diffs = detect_clip(str(CLIP), rig)
    detect_s = time.perf_counter() - start

    def tracked(ds, rg, df):
        tr = track(ds, rg, rg.camera, str(CLIP))
        found = check(ds, tr, rg, rg.camera, df, str(CLIP))
        bad = next((f for f in found if f.refuse), None)
        if bad is not None:
            raise ConfigError(CLIP.name, f"{len(ds)} frames", bad.message)
        return tr._replace(findings=found)

    t0 = time.perf_counter()
    clean = track(dets, rig, rig.camera, str(CLIP))
    track_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    clean = clean._replace(findings=check(dets, clean, rig, rig.camera, diffs, str(CLIP)))
    check_s = time.perf_counter() - t0
    noise = clean_measures(dets, clean, rig)
    records = [{"row": "clean", "what": "the shipped clip and rig, no mistake", "outcome": "flagged" if clean.findings else "clean",
                "message": [f.message for f in clean.findings], "path_rms_mm": 0.0, "path_max_mm": 0.0}]  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        for name, (what, change) in RIG_ROWS.items():
            f = Path(tmp) / f"{name}.yaml"
            f.write_text(change(RIG.read_text()))
            out, msg, tr = _outcome(lambda f=f: tracked(dets, load_rig(f), diffs))
            rms, mx = _error(tr, clean)
            records.append(
                {"row": name, "what": what, "outcome": out, "message": msg, "path_rms_mm": rms, "path_max_mm": mx}
            )
        for name, (what, ds, df) in _clip_rows(dets, diffs).items():
            out, msg, tr = _outcome(lambda ds=ds, df=df: tracked(ds, rig, np.asarray(df, float)))
            rms, mx = _error(tr, clean)
            records.append(
                {"row": name, "what": what, "outcome": out, "message": msg, "path_rms_mm": rms, "path_max_mm": mx}
            )
        # times.csv in ms under a header without a unit: the photo folder reader
        from pdm.io.video import read_frames

        photos = Path(tmp) / "photos"
        photos.mkdir()
        import cv2

        lines = ["file,t"]
        for k in range(3):
            cv2.imwrite(str(photos / f"frame_{k}.png"), np.zeros((8, 8), np.uint8))
            lines.append(f"frame_{k}.png,{k * 33.3}")
        (photos / "times.csv").write_text("\n".join(lines) + "\n")
        out, msg, _ = _outcome(lambda: list(read_frames(photos)) and clean)
        records.append({"row": "times_ms_no_unit", "what": "times.csv in ms under a header `t` without unit",
                        "outcome": out, "message": msg, "path_rms_mm": None, "path_max_mm": None})  # fmt: skip
    # --refine-intrinsics on the two wrong cameras: the refined camera and the path against the clean run's
    from pdm.vision.checks import refine_intrinsics

    refine = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("fovy_45", "k1_-0.3"):
            f = Path(tmp) / f"{name}.yaml"
            f.write_text(RIG_ROWS[name][1](RIG.read_text()))
            wrong = load_rig(f)
            est, flag = refine_intrinsics(dets, wrong, wrong.camera, str(CLIP))
            tr = track(dets, wrong._replace(camera=est), est, str(CLIP))
            rms, mx = _error(tr, clean)
            refine[name] = {"fx": float(est.K[0, 0]), "k1": float(est.dist[0]), "flag": flag.message,
                            "path_rms_mm": rms, "path_max_mm": mx}  # fmt: skip
    # the renderer asked for a camera it cannot draw
    params = load_config(ROOT / "configs" / "paper_basic.yaml")
    cam = rig.camera
    for name, what, c in (
        ("render_distortion", "render with a rig camera that has distortion", cam._replace(dist=np.array([0.05, 0, 0, 0, 0]))),
        ("render_fx_fy", "render with fx != fy", cam._replace(K=cam.K * np.array([[1.05], [1.0], [1.0]]))),
        ("render_principal", "render with an off-centre principal point", cam._replace(K=cam.K + np.array([[0, 0, 20.0], [0, 0, 0], [0, 0, 0]]))),
    ):  # fmt: skip
        out, msg, _ = _outcome(lambda c=c: check_render(rig, c, rig.pose, params, 2.5) and clean)
        records.append(
            {"row": name, "what": what, "outcome": out, "message": msg, "path_rms_mm": None, "path_max_mm": None}
        )
    for r in records:
        err = "" if r["path_rms_mm"] is None else f"  path {r['path_rms_mm']:.2f} mm rms, {r['path_max_mm']:.2f} max"
        text = r["message"] if isinstance(r["message"], str) else "; ".join(r["message"])
        print(f"{r['row']:18s} {r['outcome']:8s}{err}  {text[:160]}", file=sys.stderr if args.json else sys.stdout)
    silent_bad = [r["row"] for r in records[1:] if r["outcome"] == "silent" and (r["path_rms_mm"] or 0) > 1.0]
    summary = {
        "rows": len(records) - 1,
        "refused": sum(r["outcome"] == "refused" for r in records[1:]),
        "flagged": sum(r["outcome"] == "flagged" for r in records[1:]),
        "silent": sum(r["outcome"] == "silent" for r in records[1:]),
        "silent_over_1mm": silent_bad,
        "clean_clip": records[0]["outcome"],
        "detect_s": detect_s,
        "track_s_clean": track_s,
        "check_s_clean": check_s,
        "check_share": check_s / (detect_s + track_s + check_s),
        "frames_per_s_with_checks": len(dets) / (detect_s + track_s + check_s),
        "clean_measures": noise,
        "refine_intrinsics": refine,
    }
    if args.json:
        print(json.dumps({"records": records, "summary": summary, "machine": machine()}))
    else:
        print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
