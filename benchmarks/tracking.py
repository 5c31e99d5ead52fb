"""Camera -> tracked run -> fit, closed loop (issue 18; recorded in benchmarks/README.md, not run in CI).

Each clip: hidden slope and small-wheel radius, a run of the MuJoCo twin (native) under contact settings other
than the defaults (``fit_coverage.WORLDS``), rendered by ``pdm.report.rendering`` with the shipped rig
(``rigs/basic.yaml``, its targets' heights set from the hidden object) from a random oblique camera (1280 x 720,
30 fps, 1-2 m away, 25-70 deg elevation, random yaw, the platform's markers filling half the frame width,
random light and sensor noise, H.264), tracked by ``pdm.io.tracking.track_file`` and fitted with the rolling model
(free: slope, r_small and the release time).

    nice -n 5 python benchmarks/tracking.py --clips 30 [--duration 2.5] [--yaw-range 180] [--seed 0] [--no-fit]
        [--frames DIR] [--records FILE.jsonl] [--json]
    python benchmarks/tracking.py --explain I [--json]     # where clip I's fit error comes from (explain())

Prints one line per clip and a summary; ``--json`` prints one JSON object as the last line: rms position error
[mm] and heading error [deg] against the renderer's ground truth, the fraction of frames after the release that
were tracked, tracking frames/s, render seconds per frame (and per 6 s clip at 30 fps), and the fit's coverage
and median half-width (relative) of the 95 % intervals of the slope and r_small.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from fit_coverage import WORLDS  # noqa: E402

HIDDEN = {  # name: (low, high) SI, fit bounds, display scale, unit
    "platform.slope": ((math.radians(2.0), math.radians(3.5)), ("1 deg", "5 deg"), 180 / math.pi, "deg"),
    "object.r_small": ((0.028, 0.032), ("25 mm", "35 mm"), 1e3, "mm"),
}


IN_VIEW = 0.95  # a target is in view when this fraction of its black square is in the image and not hidden
FACE_YAW = math.radians(-65.0)  # camera yaw looking along the small wheel's outer-face normal mid-run (heading ~25 deg)


def draw_clip(rng, yaw_range=math.pi) -> dict:
    """A clip's random draws, in the order the records were made (so that ``--explain`` can skip clips without
    rendering them): hidden truth, camera elevation, yaw and distance, sensor noise and light."""
    truth = {k: float(rng.uniform(*v[0])) for k, v in HIDDEN.items()}
    elev = math.radians(rng.uniform(25, 70))
    yaw = FACE_YAW + rng.uniform(-yaw_range, yaw_range)
    dist = float(rng.uniform(1.0, 2.0))
    noise, light = float(rng.uniform(0.5, 3.0)), float(rng.uniform(0.5, 1.0))
    return {"truth": truth, "elevation": elev, "yaw": yaw, "distance": dist, "noise": noise, "light": light}


def make_clip(rng, i, tmp: Path, base, duration, width=1280, height=720, yaw_range=math.pi, rig_path=None):
    import pdm
    from pdm.io.rig import load_rig, rig_yaml
    from pdm.report.rendering import render_run, target_rig
    from pdm.vision.rig import CameraPose, intrinsics_from_fov

    draw = draw_clip(rng, yaw_range)
    truth = draw["truth"]
    world = WORLDS[i % len(WORLDS)]
    p = pdm.replace(base, {**truth, **world, "twin.backend": "mujoco"})
    p = pdm.replace(p, {"simulation.duration": duration, "simulation.n_frames": round(duration / 0.005) + 1})
    traj = pdm.simulate(p, "twin")
    rig = target_rig(load_rig(rig_path or ROOT / "rigs" / "basic.yaml"), p, traj)
    elev, yaw, dist = draw["elevation"], draw["yaw"], draw["distance"]
    centre = np.array([0.0, 0.3, 0.0])  # the middle of the rig's platform markers
    d = np.array([math.sin(yaw) * math.cos(elev), -math.cos(yaw) * math.cos(elev), math.sin(elev)])
    pose = CameraPose(tuple(centre + dist * d), tuple(centre))
    half_w = 0.5 * 0.95 / 0.5  # the markers' ~0.95 m span over half the width (issue 18: >= 50 %)
    fovy = 2 * math.atan(half_w / dist * height / width)
    cam = intrinsics_from_fov(width, height, fovy)
    render = rig.render._replace(noise=draw["noise"], light=draw["light"])
    rig = rig._replace(camera=cam, pose=pose, render=render)
    # the rig file the tracker reads: the shipped one with this object's target heights and this camera
    rig_file = tmp / f"rig{i}.yaml"
    rig_file.write_text(rig_yaml(rig))
    video = tmp / f"clip{i}.mp4"
    gt = render_run(p, traj, rig, video, cam, pose, seed=i, visible=True)
    return {
        "truth": truth,
        "world": world,
        "video": video,
        "rig_file": rig_file,
        "rig": rig,
        "gt": gt,
        "camera": {"elevation_deg": math.degrees(elev), "yaw_deg": math.degrees(yaw), "distance_m": dist},
        "render": render._asdict(),
        "fovy_deg": math.degrees(fovy),
    }


def _rms_where(err, tr, which):
    """rms [mm] of the frames whose small-wheel centre came from the small target ('small') or from the big one
    alone ('big': L0 along the axle from it), None when there are none."""
    sel = tr.from_big if which == "big" else ~tr.from_big
    return float(np.sqrt(np.mean(err[sel] ** 2)) * 1e3) if sel.any() else None


def _append(path, rec) -> None:
    """One clip's record as a JSON line, flushed at once (``--records``)."""
    if path:
        rec = {**rec, "load_average": os.getloadavg()}
        with open(path, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(rec, default=float) + "\n")
            fh.flush()


def _pooled_in_view(ok, key):
    """The fraction over all clips' in-view frames (each clip's fraction weighted by its in-view frames)."""
    rows = [(r[key], r["in_view_fraction"]) for r in ok if r.get(key) is not None]
    if not rows:
        return None
    v, w = np.array(rows).T
    return float(np.sum(v * w) / np.sum(w))


def summarise(recs, duration=None, yaw_range=None) -> dict:
    """The summary of clip records (this run's, or those read back from a ``--records`` file)."""
    ok = [r for r in recs if "rms_mm" in r]
    med = lambda key: float(np.median([r[key] for r in ok])) if ok else None  # noqa: E731
    summary = {
        "clips": len(recs),
        "tracked_clips": len(ok),
        "duration_s": duration,
        "yaw_range_deg": yaw_range,
        "rms_mm_median": med("rms_mm"),
        "rms_mm_all": float(np.sqrt(np.mean([r["rms_mm"] ** 2 for r in ok]))) if ok else None,
        "rms_heading_deg_median": med("rms_heading_deg"),
        "rms_heading_deg_all": float(np.sqrt(np.mean([r["rms_heading_deg"] ** 2 for r in ok]))) if ok else None,
        "rms_mm_worst": float(max(r["rms_mm"] for r in ok)) if ok else None,
        "tracked_fraction_median": med("tracked_fraction"),
        "tracked_in_view_all": _pooled_in_view(ok, "tracked_in_view"),
        "both_in_view_all": _pooled_in_view(ok, "both_in_view"),
        "in_view_fraction_median": med("in_view_fraction") if all("in_view_fraction" in r for r in ok) else None,
        "track_fps_median": med("track_fps"),
        "render_s_per_frame_median": float(np.median([r["render_s"] / r["frames"] for r in recs])) if recs else None,
    }
    if recs:
        summary["render_s_6s_clip"] = summary["render_s_per_frame_median"] * 181
    for k in HIDDEN:
        fits = [r["fit"][k] for r in ok if "fit" in r]
        if fits:
            summary[f"coverage_{k}"] = float(np.mean([f["ci95"][0] <= f["truth"] <= f["ci95"][1] for f in fits]))
            summary[f"half_width_rel_{k}"] = float(
                np.median([(f["ci95"][1] - f["ci95"][0]) / 2 / f["truth"] for f in fits])
            )
            summary[f"error_rel_median_{k}"] = float(
                np.median([abs(f["value"] - f["truth"]) / f["truth"] for f in fits])
            )
            summary[f"fitted_clips_{k}"] = len(fits)
    return summary


def _fit_csv(base, text: str, path: Path, truth: dict) -> dict:
    """Fit a tracked-run CSV ``text`` the way the benchmark does: {parameter: (relative error, relative
    half-width of the 95 % interval)}."""
    from pdm.inverse.fit import fit
    from pdm.io.specs import build_fit_problem

    path.write_text(text)
    free = {
        k: {"initial": f"{v[2] * (v[0][0] + v[0][1]) / 2:.6g} {v[3]}", "bounds": list(v[1])} for k, v in HIDDEN.items()
    }
    entry = {"file": str(path), "label": "run", "time_offset": {"initial": "0 s", "bounds": ["-0.1 s", "0.1 s"]}}
    res = fit(build_fit_problem(base, [entry], free))
    return {
        k: ((res.values[k] - truth[k]) / truth[k], (res.ci95[k][1] - res.ci95[k][0]) / 2 / truth[k]) for k in HIDDEN
    }


def explain(i: int, seed: int, duration: float, yaw_range: float, base) -> dict:
    """Where clip ``i``'s fit error comes from: the same fit on (a) the tracked run, (b) the clip tracked with the
    true camera pose, (c) the renderer's truth at the tracked frames without noise (the model form alone) and
    (d) that truth with 0.25 mm of white noise (benchmarks/README.md, issue 18); and the tracked path's scale
    error against the truth. Returns {"fits": {name: {parameter: (relative error, relative half-width)}},
    "scale_error": relative}."""
    import pdm.vision.track as vt
    from pdm.io.tracking import _CACHE, track_file, tracked_csv
    from pdm.vision.camera import look_at

    rng = np.random.default_rng(seed)
    for _ in range(i):
        draw_clip(rng, yaw_range)
    out = {}
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        clip = make_clip(rng, i, tmp, base, duration, yaw_range=yaw_range)
        gt, truth = clip["gt"], clip["truth"]
        tr = track_file(str(clip["video"]), str(clip["rig_file"]), progress=False)
        out["tracked"] = _fit_csv(base, tracked_csv(tr, str(clip["video"])), tmp / "a.csv", truth)
        # the tracked path's scale against the truth: a similarity fit (Umeyama) of one to the other
        P, Q = tr.xy_surface - tr.xy_surface.mean(0), gt.xy[tr.frame] - gt.xy[tr.frame].mean(0)
        sv = np.linalg.svd(Q.T @ P, compute_uv=False)
        scale_error = float(np.sum(sv) / np.sum(P**2) - 1.0)
        # (b) the tracker's pose step replaced by the renderer's camera (a diagnostic only)
        R, t = look_at(clip["rig"].pose.position, clip["rig"].pose.look_at)
        solve = vt.camera_pose

        def true_pose(dets, *a, **k):
            fitted = solve(dets, *a, **k)
            return fitted._replace(R=np.repeat(R[None], len(dets), 0), t=np.repeat(t[None], len(dets), 0))

        vt.camera_pose = true_pose
        try:
            _CACHE.clear()
            tr_true = track_file(str(clip["video"]), str(clip["rig_file"]), progress=False)
        finally:
            vt.camera_pose = solve
            _CACHE.clear()
        out["tracked, true camera pose"] = _fit_csv(
            base, tracked_csv(tr_true, str(clip["video"])), tmp / "b.csv", truth
        )
        rest = int(np.argmin(np.abs(gt.t)))
        k = tr.frame
        for name, sigma in (("truth, no noise", 0.0), ("truth + 0.25 mm white noise", 0.25e-3)):
            noise = np.random.default_rng(1)
            xy = gt.xy[k] - gt.xy[rest] + noise.normal(0.0, sigma, (len(k), 2))
            hd = gt.heading[k] - gt.heading[rest] + noise.normal(0.0, math.sqrt(2) * sigma / 0.213, len(k))
            rows = ["t [s],x [mm],y [mm],heading [deg]"]
            rows += [
                f"{gt.t[j]:.6f},{1e3 * a:.4f},{1e3 * b:.4f},{math.degrees(h):.5f}" for j, (a, b), h in zip(k, xy, hd)
            ]
            out[name] = _fit_csv(base, "\n".join(rows) + "\n", tmp / "c.csv", truth)
    return {"fits": out, "scale_error": scale_error}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--clips", type=int, default=30)
    ap.add_argument("--duration", type=float, default=2.5, help="seconds of the run after the release")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-fit", action="store_true")
    ap.add_argument(
        "--yaw-range",
        type=float,
        default=180.0,
        help="camera yaw uniform within +/- this many deg of the small wheel's face normal (default 180: any yaw)",
    )
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--rig", metavar="RIG.yaml", help="the rig rendered and tracked (default: rigs/basic.yaml)")
    ap.add_argument(
        "--records",
        metavar="FILE.jsonl",
        help="append each clip's record here as one JSON line as soon as it is done (a partial run still counts)",
    )
    ap.add_argument("--frames", metavar="DIR", help="save each clip's middle frame here as PNG (to look at)")
    ap.add_argument(
        "--explain",
        type=int,
        metavar="I",
        help="re-make clip I (0-based) only and fit it four ways: where its error comes from (see explain())",
    )
    args = ap.parse_args(argv)

    import pdm

    pdm.setup_jax()
    from _machine import machine

    if args.explain is not None:
        base = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
        got = explain(args.explain, args.seed, args.duration, math.radians(args.yaw_range), base)
        print(f"tracked path's scale against the truth: {100 * got['scale_error']:+.3f} %")
        for name, per in got["fits"].items():
            print(
                f"{name:30s} "
                + "  ".join(
                    f"{k.split('.')[-1]} {100 * e:+.3f} % (half-width {100 * h:.3f} %)" for k, (e, h) in per.items()
                )
            )
        if args.json:
            print(json.dumps({"clip": args.explain, "seed": args.seed, **got}))
        return 0

    from pdm.inverse.fit import fit
    from pdm.io.specs import build_fit_problem
    from pdm.io.tracking import track_file, tracked_csv

    base = pdm.load_config(ROOT / "configs" / "paper_basic.yaml")
    rng = np.random.default_rng(args.seed)
    recs = []
    with tempfile.TemporaryDirectory() as tmpd:
        tmp = Path(tmpd)
        for i in range(args.clips):
            clip = make_clip(
                rng, i, tmp, base, args.duration, yaw_range=math.radians(args.yaw_range), rig_path=args.rig
            )
            gt = clip["gt"]
            if args.frames:
                import cv2

                from pdm.io.video import read_frames

                mid = len(gt.t) // 2
                for k, (_t, g) in enumerate(read_frames(clip["video"])):
                    if k == mid:
                        Path(args.frames).mkdir(parents=True, exist_ok=True)
                        cv2.imwrite(str(Path(args.frames) / f"clip{i}.png"), g)
                        break
            ts = time.perf_counter()
            try:
                tr = track_file(str(clip["video"]), str(clip["rig_file"]), progress=False)
            except Exception as e:  # a clip the tracker refuses is a data point, not a crash
                recs.append({"i": i, "error": str(e), "render_s": gt.seconds, "frames": len(gt.t)})
                recs[-1]["camera"] = clip["camera"]
                _append(args.records, recs[-1])
                print(f"[{i + 1}] refused: {e}", file=sys.stderr)
                continue
            track_s = time.perf_counter() - ts
            err = np.linalg.norm(tr.xy_surface - gt.xy[tr.frame], axis=1)
            dh = tr.heading_surface - gt.heading[tr.frame]
            dh -= 2 * np.pi * np.round(dh / (2 * np.pi))
            after = int(np.sum(gt.t >= 0))
            # in view: a target of each wheel with its black square at least IN_VIEW inside the image and unhidden
            # (the renderer's segmentation); the ">= 98 % of the frames where both targets are in view"
            wheel = np.array([t.wheel for t in clip["rig"].targets])
            seen = gt.visible >= IN_VIEW
            in_view = (gt.t >= 0) & seen[:, wheel == "small"].any(axis=1) & seen[:, wheel == "big"].any(axis=1)
            written = np.zeros(len(gt.t), bool)
            written[tr.frame] = True
            both = np.zeros(len(gt.t), bool)
            both[tr.frame[tr.both]] = True
            rec = {
                "i": i,
                "truth": clip["truth"],
                "world": clip["world"],
                "camera": clip["camera"],
                "render": clip["render"],
                "frames": len(gt.t),
                "render_s": gt.seconds,
                "track_fps": len(gt.t) / track_s,
                "tracked_fraction": len(tr.t) / after,
                "in_view_fraction": float(np.sum(in_view) / after),
                "tracked_in_view": float(np.mean(written[in_view])) if in_view.any() else None,
                "both_in_view": float(np.mean(both[in_view])) if in_view.any() else None,
                "both_fraction": float(np.mean(tr.both)),
                "small_seen_fraction": float(np.mean(~tr.from_big)),
                "rms_mm_small_seen": _rms_where(err, tr, "small"),
                "rms_mm_big_only": _rms_where(err, tr, "big"),
                "rms_mm": float(np.sqrt(np.mean(err**2)) * 1e3),
                "rms_heading_deg": float(np.degrees(np.sqrt(np.mean(dh**2)))),
                "release_error_ms": float((tr.t_release - (-gt.t[0] + 0.0)) * 1e3) if gt.t[0] < 0 else None,
                "flags": [f.message for f in tr.findings],  # the tracker's checks (issue 29): a clean clip has none
            }
            if not args.no_fit:
                csv = tmp / f"run{i}.csv"
                csv.write_text(tracked_csv(tr, str(clip["video"])))
                free = {
                    k: {"initial": f"{v[2] * (v[0][0] + v[0][1]) / 2:.6g} {v[3]}", "bounds": list(v[1])}
                    for k, v in HIDDEN.items()
                }
                entry = {
                    "file": str(csv),
                    "label": "run",
                    "time_offset": {"initial": "0 s", "bounds": ["-0.1 s", "0.1 s"]},
                }
                fs = time.perf_counter()
                try:
                    res = fit(build_fit_problem(base, [entry], free))
                    rec["fit"] = {
                        k: {"value": res.values[k], "ci95": list(res.ci95[k]), "truth": clip["truth"][k]}
                        for k in HIDDEN
                    }
                    rec["fit_s"] = time.perf_counter() - fs
                except Exception as e:
                    rec["fit_error"] = str(e)
            recs.append(rec)
            _append(args.records, rec)
            f = rec.get("fit", {})
            print(
                f"[{i + 1}/{args.clips}] rms {rec['rms_mm']:.2f} mm, heading {rec['rms_heading_deg']:.2f} deg, "
                f"tracked {rec['tracked_fraction']:.1%} (in view {rec['in_view_fraction']:.0%}, of those "
                f"{rec['tracked_in_view'] or 0:.1%}), {rec['track_fps']:.0f} fps, render {rec['render_s']:.0f} s; "
                + " ".join(
                    f"{k.split('.')[-1]} {(v['value'] - v['truth']) / v['truth']:+.2%}"
                    f"{'' if v['ci95'][0] <= v['truth'] <= v['ci95'][1] else ' (missed)'}"
                    for k, v in f.items()
                ),
                file=sys.stderr,
                flush=True,
            )
    summary = summarise(recs, args.duration, args.yaw_range)
    summary["machine"] = machine()
    for k, v in summary.items():
        if k != "machine":
            print(f"{k:32s} {v}")
    if args.json:
        print(json.dumps({"summary": summary, "clips": recs}, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
